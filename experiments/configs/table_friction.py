"""Paper supplementary table: random friction coefficients (MANO), evaluation only."""

from graspxl_jax.experiment.config import Group, Line, Row, Table

from ._common import MANO, MESH_DIFFERS, MESH_TEST, paper

ROWS = [
    Row(
        "friction-random",
        MESH_TEST,
        5,
        paper(80.5),
        "paper supplementary table 'Evaluation with random friction coefficients'",
        "each object's friction drawn uniformly in 3.0 +- 0.3 (our default is 3.0, the "
        "original code's; the paper does not give its default), seeded per object; the "
        f"policy is trained with friction 3.0; the paper does not name the test set: ours is "
        f"the mesh test set; {MESH_DIFFERS}.",
        training=MANO,
        friction_spread=0.3,
    )
]

TABLES = [
    Table(
        "friction",
        "Supplementary: random friction coefficients (MANO)",
        (
            Group(
                "test set not named by the paper (ours: the mesh test set, 5 objectives per "
                "object)",
                ("success", "midpoint_cm"),
            ),
        ),
        (
            Line("Original experiment", ("t2-ours-mesh",), paper=(paper(81.6),)),
            Line("Random friction coefficient", ("friction-random",)),
        ),
        note="The paper prints a second column 'Mid. Error' of 0.283 (original) and 0.285 "
        "(random friction), without unit; 0.28 cm would be far below every other midpoint "
        "error it reports, so it is probably another error column: we leave it out. Its "
        "'original' success, 81.6 %, matches none of its other tables.",
    )
]
