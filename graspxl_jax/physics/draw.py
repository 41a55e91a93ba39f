"""`Draw`: one episode's changes to a world's object physics, which both backends apply.

The env draws one per episode where ``env.randomize`` asks for it
(`graspxl_jax.env.randomize`) and passes it to every ``init`` / ``step``; without one a backend
steps the world's model as it is. The object's mass and its principal inertia scale together
(its density does), and its pieces' sliding friction scales (a contact takes the larger of its
two geoms' frictions, so the object's sets every hand-object and object-table contact while
it is above the hand's and the table's: 3.0 against 1.0 by default). Constants MuJoCo derives
from the masses when a model is compiled (``body_subtreemass``, the ``invweight0`` that scale
the constraint regularisation) are not recomputed, on either backend.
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


def object_rows(index: SceneIndex) -> tuple[int, np.ndarray]:
    """``(body, geoms)``: the object's body id and its ``(P,)`` piece geom ids."""
    return int(index.object_body_id), np.asarray(index.piece_geom_ids, np.int64)
