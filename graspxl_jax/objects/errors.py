"""Object-pipeline errors: each carries a short machine-readable ``code`` for the manifest."""

from __future__ import annotations

from graspxl_jax.errors import MeshError


class ObjectError(MeshError):
    """An input that cannot become an `ObjectAsset`.

    Attributes:
      code: short reason code written to the manifest (``empty_file``, ``flat_mesh``, ...).
    """

    def __init__(self, code: str, message: str):
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message


class FilteredError(ObjectError):
    """A valid mesh rejected by the paper's size filter (manifest status ``filtered``)."""
