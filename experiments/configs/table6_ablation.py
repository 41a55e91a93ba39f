"""Paper Table 6: ablations (MANO), each a training run of its own."""

from graspxl_jax.experiment.config import Line, Row, Table

from ._common import PARTNET, SETS, SHAPENET, paper, training

ABLATIONS = {  # key: (label, train overrides, paper PartNet, paper ShapeNet, note)
    "no-guidance": (
        "w/o Guidance",
        ("env.guidance.wrist=False",),
        paper(90.0, 3.22, 0.394, 0.425, 82.2),
        paper(68.5, 3.74, 0.455, 0.528),
        "no wrist guidance in training and evaluation (env.guidance.wrist=False)",
    ),
    "no-distance": (
        "w/o Distance",
        ("env.observation.distance_features=False",),
        paper(81.6, 2.90, 0.419, 0.475, 84.2),
        paper(70.7, 3.34, 0.467, 0.510),
        "nearest-point vectors zeroed in the observation "
        "(env.observation.distance_features=False); the reward's distance terms stay",
    ),
    "no-curriculum": (
        "w/o Curriculum",
        ("curriculum.fixed_fraction=0.0",),
        paper(96.2, 4.12, 0.381, 0.462, 88.8),
        paper(79.6, 4.60, 0.396, 0.461),
        "every chunk in phase free (object free, grasp-heavy weights) from the start",
    ),
}

ROWS = []
for key, (label, overrides, *numbers, note) in ABLATIONS.items():
    run = training("mano", *overrides, name=f"tables-mano-{key}", note=note)
    for (set_key, (objects, per_object, set_name, differs)), numbers_of_set in zip(
        SETS.items(), numbers, strict=True
    ):
        ROWS.append(
            Row(
                f"t6-{key}-{set_key}",
                objects,
                per_object,
                numbers_of_set,
                f"paper Table 6, {label}, {set_name}",
                f"{differs}; the ablation is its training's: {note}.",
                training=run,
            )
        )

TABLES = [
    Table(
        "6",
        "Table 6: ablations (MANO)",
        (PARTNET, SHAPENET),
        tuple(
            Line(label, (f"t6-{key}-procedural", f"t6-{key}-mesh"))
            for key, (label, *_) in ABLATIONS.items()
        )
        + (Line("Ours", ("t2-ours-procedural", "t2-ours-mesh")),),
        reference="Ours",
    )
]
