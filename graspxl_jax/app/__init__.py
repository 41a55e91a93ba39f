"""The browser app: load a mesh, pick the objectives on it, run, watch and export the motion.

``python -m graspxl_jax.app`` (or ``make app``) serves the page (viser) on 127.0.0.1; see
docs/app.md. From Python::

    from graspxl_jax.app import Choices, GraspApp
    app = GraspApp(Choices(object_name="mug-0000", num=2), port=8080)
    app.set_heading((0, -1, -0.3)); result = app.run(); app.export()
"""

from graspxl_jax.app.choices import Choices, unit_heading
from graspxl_jax.app.panel import CLICK_MODES, results_table
from graspxl_jax.app.server import GraspApp

__all__ = ["CLICK_MODES", "Choices", "GraspApp", "results_table", "unit_heading"]
