"""Paper Table 7: objective combinations (MANO), evaluation only: the components that are not
given take their defaults (roll: narrowest grasp width; midpoint: graspable centroid)."""

from graspxl_jax.experiment.config import Line, Row, Table

from ._common import MANO, PARTNET, SETS, SHAPENET, paper

COMBINATIONS = {  # key: (label, given, paper PartNet, paper ShapeNet)
    "direction": (
        "Direction",
        ("heading",),
        paper(96.1, None, 0.256, None, 90.2),
        paper(82.5, None, 0.268, None),
    ),
    "direction-rotation": (
        "Direction+Rotation",
        ("heading", "roll"),
        paper(95.1, None, 0.263, 0.303, 87.9),
        paper(81.8, None, 0.276, 0.320),
    ),
    "direction-midpoint": (
        "Direction+Midpoint",
        ("heading", "midpoint"),
        paper(95.2, 2.84, 0.268, None, 88.7),
        paper(81.4, 3.15, 0.284, None),
    ),
}

ROWS = []
for key, (label, given, *numbers) in COMBINATIONS.items():
    for (set_key, (objects, per_object, set_name, differs)), numbers_of_set in zip(
        SETS.items(), numbers, strict=True
    ):
        ROWS.append(
            Row(
                f"t7-{key}-{set_key}",
                objects,
                per_object,
                numbers_of_set,
                f"paper Table 7, {label}, {set_name}",
                f"the same headings as t2-ours-{set_key} (same seed), the other components "
                f"at our defaults; {differs}.",
                training=MANO,
                given=given,
            )
        )

TABLES = [
    Table(
        "7",
        "Table 7: objective combinations (MANO)",
        (PARTNET, SHAPENET),
        tuple(
            Line(label, (f"t7-{key}-procedural", f"t7-{key}-mesh"))
            for key, (label, *_) in COMBINATIONS.items()
        )
        + (Line("Dir.+Rot.+Mid.", ("t2-ours-procedural", "t2-ours-mesh")),),
        note="Errors of components that are not given are not reported (as in the paper), "
        "though the result files hold them (measured against the defaults).",
    )
]
