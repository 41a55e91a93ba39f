"""Paper Table 5: other hands, each trained on its own with the default settings (LEAP is
ours only: the paper has no LEAP line)."""

from graspxl_jax.experiment.config import Line, Row, Table

from ._common import PARTNET, SETS, SHAPENET, TRAININGS, paper

PAPER = {
    "shadow": (paper(94.0, 3.57, 0.317, 0.320, 83.4), paper(83.2, 3.67, 0.363, 0.381)),
    "allegro": (paper(95.3, 4.38, 0.291, 0.300, 81.1), paper(83.4, 4.45, 0.271, 0.292)),
    "faive": (paper(95.8, 2.85, 0.228, 0.243, 88.7), paper(82.4, 3.44, 0.250, 0.262)),
    "leap": (None, None),
}
HAND_DIFFERS = {
    "shadow": "Menagerie's Shadow E3M5 model instead of the paper's Shadow URDF",
    "allegro": "Menagerie's Allegro V4 model instead of the paper's Allegro URDF",
    "faive": "our MJCF of the Faive P0 (rolling joints as tendons) instead of the paper's model",
    "leap": "not in the paper: Menagerie's LEAP hand",
}
LABEL = {"shadow": "Shadow", "allegro": "Allegro", "faive": "Faive", "leap": "LEAP"}

ROWS = []
for hand, numbers in PAPER.items():
    for (key, (objects, per_object, set_name, differs)), numbers_of_set in zip(
        SETS.items(), numbers, strict=True
    ):
        ROWS.append(
            Row(
                f"t5-{hand}-{key}",
                objects,
                per_object,
                numbers_of_set,
                f"paper Table 5, {LABEL[hand]}, {set_name}" if numbers_of_set else "not in paper",
                f"{HAND_DIFFERS[hand]}; {differs}.",
                training=TRAININGS[hand],
            )
        )

TABLES = [
    Table(
        "5",
        "Table 5: generalisation to other hands",
        (PARTNET, SHAPENET),
        tuple(
            Line(LABEL[hand], (f"t5-{hand}-procedural", f"t5-{hand}-mesh"))
            for hand in ("allegro", "shadow", "faive", "leap")
        )
        + (Line("MANO", ("t2-ours-procedural", "t2-ours-mesh")),),
        note="MANO is our capsule hand of MANO's topology (docs/hands.md), not the MANO mesh "
        "model; its line is Table 2's Ours.",
    )
]
