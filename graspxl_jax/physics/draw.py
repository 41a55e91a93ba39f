"""`Draw`: one episode's changes to a world's object physics, which both backends apply.

The env draws one per episode where ``env.randomize`` asks for it
(`graspxl_jax.env.randomize`) and passes it to every ``init`` / ``step``; without one a backend
steps the world's model as it is. The object's mass and its principal inertia scale together
(its density does), and its pieces' sliding friction scales (a contact takes the larger of its
two geoms' frictions, so the object's sets every hand-object and object-table contact while
it is above the hand's and the table's: 3.0 against 1.0 by default). The constants MuJoCo derives
from the object's mass when it compiles a model scale with it (`MASS_FIELDS`), on both
backends.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import numpy as np

from graspxl_jax.scene.index import SceneIndex


class Draw(NamedTuple):
    """Factors on one world's object (``()`` each; a `WorldBatch` batches them).

    Attributes:
      mass_scale: on the object's mass and inertia.
      friction_scale: on its pieces' sliding friction.
    """

    mass_scale: jax.Array
    friction_scale: jax.Array


def object_rows(index: SceneIndex) -> tuple[int, np.ndarray, np.ndarray]:
    """``(body, geoms, dofs)``: the object's body id, its ``(P,)`` piece geom ids and the
    ``(6,)`` dof addresses of its free joint."""
    dofs = int(index.object_dof_adr) + np.arange(6)
    return int(index.object_body_id), np.asarray(index.piece_geom_ids, np.int64), dofs


MASS_FIELDS = (
    ("body_mass", "body", 1),
    ("body_inertia", "body", 1),
    ("body_subtreemass", "body", 1),
    ("body_invweight0", "body", -1),
    ("dof_M0", "dofs", 1),
    ("dof_invweight0", "dofs", -1),
)
"""The model fields a mass factor ``s`` changes: ``(name, rows, power)``, the field's rows of
the object (its body or its free joint's dofs) times ``s ** power``. Beside the mass and
inertia, the constants MuJoCo derives from them when it compiles (`mujoco.mj_setConst`): the
object's subtree mass, its diagonal inertia at ``qpos0`` and its inverse weights, which scale
the constraints' regularisation. Left at the compiled object's, a heavier or lighter object
has the wrong contact softness, and 5 of 16 training objects dropped on the table blow up at
twice the mass (3 of 16 at half; none with these set, which equal `mj_setConst`'s to 1e-15).
The object is a free body with no children, so each is exactly a factor."""
