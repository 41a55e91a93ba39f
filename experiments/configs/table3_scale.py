"""Paper Table 3: object scale (MANO): the mesh test set rescaled by the Objaverse rule."""

from graspxl_jax.experiment.config import Group, Line, Row, Table

from ._common import MANO, paper, scaled

SIZES = {
    "small": ("Small", paper(85.9, 3.20, 0.311, 0.362)),
    "medium": ("Medium", paper(84.5, 3.16, 0.274, 0.315)),
    "large": ("Large", paper(79.0, 3.50, 0.271, 0.306)),
}

ROWS = [
    Row(
        f"t3-{size}",
        scaled(size),
        5,
        numbers,
        f"paper Table 3, {label}",
        "90 rescaled random URDFs instead of 503k Objaverse objects; 5 objectives per object "
        "(the paper does not say how many); objects that our size filter (docs/objects.md) rejects "
        "after rescaling are skipped (listed in the result).",
        training=MANO,
    )
    for size, (label, numbers) in SIZES.items()
]

TABLES = [
    Table(
        "3",
        "Table 3: object scale (MANO; Objaverse in the paper)",
        (
            Group(
                "Objaverse test set (ours: rescaled held-out random URDFs, "
                "5 objectives per object)",
                ("success", "midpoint_cm", "heading_rad", "rotation_rad"),
            ),
        ),
        tuple(Line(label, (f"t3-{size}",)) for size, (label, _) in SIZES.items())
        + (
            Line(
                "Average",
                (tuple(f"t3-{size}" for size in SIZES),),
                paper=(paper(82.2, 3.32, 0.279, 0.319),),
            ),
        ),
        note="Our Average pools the trials of the three rows.",
    )
]
