"""``python -m graspxl_jax.rollout [--hand mano] [--policy DIR|pd] [--object SRC]
[--heading x,y,z] [--rotation RAD] [--midpoint x,y,z] [--graspable SELECTOR] [--num K]
[--seed S] [--out DIR] [--export-meshes [obj|glb]]``.

Grasps one object with K objectives in one batch and writes ``motion.npz``, ``metrics.json``,
``video.mp4``, ``video.gif`` and the original GraspXL layout (``graspxl/``) to ``--out``
(default ``./rollout_out``). ``--object`` is a mesh or URDF file or a procedural name, as one
source of train's ``--objects``. With no arguments: the shipped MANO policy (the PD baseline
while none is shipped), ``procedural:mug-0000`` and one sampled objective. See
docs/rollout.md.
"""

# The rollout's options (this docstring is its --help): `RolloutOptions`, shared by the command
# (``rollout/__main__.py``) and the app, which builds one from its choices.

from __future__ import annotations

from graspxl_jax.cli import BackendOptions, ObjectCacheOption, ProgressOption, SetOption
from graspxl_jax.options import frozen, option

OBJECT_NAME_REMOVED = {"--object-name": "use --object procedural:NAME (e.g. procedural:mug-0000)"}
"""The flag ``--object`` replaced (the rollout's and the app's)."""


@frozen
class RolloutOptions(SetOption, ObjectCacheOption, BackendOptions, ProgressOption):
    """The rollout command's options (each field one flag; ``--help`` says what it means)."""

    PROG = "python -m graspxl_jax.rollout"
    RAW_DESCRIPTION = True
    REMOVED = OBJECT_NAME_REMOVED

    hand: str | None = option(None, help="hand name (default: the policy's, else mano)")
    policy: str | None = option(
        None, metavar="DIR", help="run or checkpoint directory, or 'pd' for the baseline"
    )
    object: str | None = option(
        None,
        metavar="SRC",
        help="mesh or URDF file, or procedural:<family>-<seed> (default procedural:mug-0000)",
    )
    heading: str | None = option(None, metavar="x,y,z", help="approach direction (world frame)")
    rotation: str | None = option(None, metavar="RAD", help="wrist roll about the heading (rad)")
    midpoint: str | None = option(
        None, metavar="x,y,z", help="target hand midpoint (world frame, m)"
    )
    graspable: str | None = option(
        None, metavar="SELECTOR", help="graspable-area selector: JSON text or .json file"
    )
    mass: float | None = option(
        None, metavar="KG", help="the object's mass (default: the pipeline's estimate or a URDF's)"
    )
    num: int = option(1, metavar="K", help="objectives (worlds), 1 batch")
    seed: int = option(0, help="objective sampling seed")
    out: str = option("rollout_out", metavar="DIR", help="output directory")
    export_meshes: str | None = option(
        None,
        nargs="?",
        const="obj",
        choices=("obj", "glb"),
        metavar="obj|glb",
        help="also write per-frame hand and object meshes (default format obj)",
    )
    no_video: bool = option(False, help="skip rendering")
    attempts: int = option(
        1,
        metavar="A",
        help="episodes a world may take: a grasp-plan policy reruns a failed world with "
        "another drawn plan, up to A (1-8; default 1)",
    )

    def inputs(self):
        """The checked `graspxl_jax.rollout.Inputs` of these options (what the command and
        the app roll out; no mesh processing, no compile).

        Raises:
          GraspXLError: (a subclass for) the first bad input.
        """
        from graspxl_jax.rollout.run import check_inputs

        return check_inputs(
            hand=self.hand,
            policy=self.policy,
            source=self.object,
            heading=self.heading,
            rotation=self.rotation,
            midpoint=self.midpoint,
            graspable=self.graspable,
            mass=self.mass,
            num=self.num,
            seed=self.seed,
            overrides=self.set,
            backend=self.backend,
            threads=self.threads,
            attempts=self.attempts,
        )

    def command_line(self) -> str:
        """The equivalent shell command, ``python -m graspxl_jax.rollout ...``."""
        import shlex

        return shlex.join([*self.PROG.split(), *self.argv()])
