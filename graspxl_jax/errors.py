"""Package exceptions, raised at API boundaries with messages a user can act on."""


class GraspXLError(Exception):
    """Base class of every error graspxl_jax raises on purpose."""


class HandError(GraspXLError):
    """Unknown hand, unreadable hand file, or a hand asset that cannot be found."""


class MeshError(GraspXLError):
    """An object mesh that cannot be loaded, cleaned, decomposed or labelled."""


class ObjectiveError(GraspXLError):
    """An invalid grasp objective (zero or NaN heading, midpoint off the object, ...)."""


class SceneError(GraspXLError):
    """Objects or hands that cannot share one batched MJX scene."""


class CheckpointError(GraspXLError):
    """A missing, corrupt or mismatched checkpoint."""
