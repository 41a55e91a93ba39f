"""Paper Table 2: method comparison (MANO), ours vs the PD baseline, on both test sets."""

from graspxl_jax.experiment.config import Line, Row, Table

from ._common import MANO, OURS, PARTNET, SETS, SHAPENET, paper

PD = {
    "procedural": paper(26.5, 4.30, 0.767, 0.857, 13.0),
    "mesh": paper(21.9, 4.60, 0.850, 0.964),
}

ROWS = []
for key, (objects, per_object, set_name, differs) in SETS.items():
    ROWS += [
        Row(
            f"t2-ours-{key}",
            objects,
            per_object,
            OURS[key],
            f"paper Table 2, Ours, {set_name}",
            differs + ".",
            training=MANO,
        ),
        Row(
            f"t2-pd-{key}",
            objects,
            per_object,
            PD[key],
            f"paper Table 2, PD, {set_name}",
            differs + "; our PD baseline is a heuristic closed-hand reference driven by the "
            "env's guidance (docs/evaluation.md), not SynH2R's optimised grasp references.",
            baseline="pd",
            hand="mano",
        ),
    ]

TABLES = [
    Table(
        "2",
        "Table 2: method comparison (MANO)",
        (PARTNET, SHAPENET),
        (
            Line("PD", ("t2-pd-procedural", "t2-pd-mesh")),
            Line("Ours", ("t2-ours-procedural", "t2-ours-mesh")),
        ),
        note="The paper's SynH2R line (82.3 / 65.8 % success) is not reproduced: SynH2R's "
        "reference optimisation and its tracking policy are not part of this project.",
    )
]
