"""Controllers: the PD and guidance baselines, trained policies from disk, and `build`, which
turns plain arguments into a `ControllerChoice` (hand, env config, scene config and, given an
env, the batched ``controller(state) -> action``). See docs/evaluation.md.

>>> choice = build("pd", hand="mano")        # doctest: +SKIP
>>> controller = choice.make(env)            # doctest: +SKIP
"""

from graspxl_jax.control.baselines import (
    Controller,
    PDBaseline,
    guidance_controller,
    pd_controller,
    pd_env_config,
)
from graspxl_jax.control.choice import (
    DEFAULT_HAND,
    KINDS,
    LIFT_STEPS,
    PD,
    POLICIES_DIR,
    SHIPPED,
    ControllerChoice,
    build,
    shipped,
    shipped_policy_dir,
)
from graspxl_jax.control.policy import RETRY_STD_SCALE, Policy, load_policy, policy_controller
from graspxl_jax.train.checkpoint import find_checkpoint

__all__ = [
    "DEFAULT_HAND",
    "KINDS",
    "LIFT_STEPS",
    "PD",
    "POLICIES_DIR",
    "RETRY_STD_SCALE",
    "SHIPPED",
    "Controller",
    "ControllerChoice",
    "PDBaseline",
    "Policy",
    "build",
    "find_checkpoint",
    "guidance_controller",
    "load_policy",
    "pd_controller",
    "pd_env_config",
    "policy_controller",
    "shipped",
    "shipped_policy_dir",
]
