"""The PD baseline's outcomes on both backends: lifted or not agree on >= 80 % of the trials.

Slow (`make test-slow`): MJX steps the 30 trials at a few dozen control steps per second on a
CPU. MANO, and Shadow at its run config's physics (its doubled finger gains, issue 46: 28 of 30
agree, 16 lifted on each backend, measured 2026-12-24). The six procedural families' first
seeds, five sampled objectives each, the paper's protocol (100 grasp + 30 hold + 50 lift
steps). The backends differ in collision (MJX's
convex-convex manifold against MuJoCo's CCD), precision (float32 against float64) and the
solver's warm start (docs/design.md, "Physics backends"); a trial near the edge of success may
go either way, so the outcome of every trial is not expected to agree, most are.

The band is the measured one: 26 of the 30 trials agree (86.7 %; 87.3 % on the 150 validation
trials), native MuJoCo lifting 17 and MJX 16. Asserted: >= 24 of 30 agree (80 %: two trials of
slack for another CPU's rounding), the two success counts within 3 of each other, each strictly
between 0 and 30 (not trivially all equal). Native against native at impratio 10.001 agrees on
98 %, so the gap is the backends' physics (issue 31). A crash is a failure, not an xfail.
"""

import numpy as np
import pytest

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("agreement")]

OBJECTS = [
    f"procedural:{f}-0000" for f in ("mug", "bottle", "wine_glass", "hammer", "knife", "scissors")
]


AGREE_AT_LEAST = 24  # of the 30 trials (measured: 26)


@pytest.mark.parametrize("hand_name", ["mano", "shadow"])
def test_pd_outcomes_agree_across_backends(hand_name):
    from graspxl_jax.config import scene_config, train_config
    from graspxl_jax.control import LIFT_STEPS, PDBaseline, pd_controller, pd_env_config
    from graspxl_jax.env import default_config
    from graspxl_jax.evaluate.protocol import evaluate
    from graspxl_jax.hands import hand_spec
    from graspxl_jax.objects import prepare

    hand = hand_spec(hand_name)
    scene = scene_config(train_config(hand_name))  # the hand's physics (Shadow: finger gain 2)
    objects = [(s, prepare(s)) for s in OBJECTS]
    cfg = pd_env_config(default_config("free"))
    cfg.episode.lift_steps = LIFT_STEPS

    def make(env):
        return pd_controller(env.unwrapped.scene, env.unwrapped.config, PDBaseline())

    success = {}
    for backend in ("native", "mjx"):
        result = evaluate(
            hand,
            objects,
            cfg,
            make,
            per_object=5,
            seed=0,
            progress=False,
            backend=backend,
            scene_config=scene,
        )
        assert result["backend"] == backend
        success[backend] = np.array([t["success"] for t in result["trials"]]) > 0.5
    assert len(success["native"]) == len(success["mjx"]) == 30
    agree = int((success["native"] == success["mjx"]).sum())
    assert agree >= AGREE_AT_LEAST, (agree, success)
    lifted = {b: int(s.sum()) for b, s in success.items()}
    assert abs(lifted["native"] - lifted["mjx"]) <= 3, lifted
    assert all(0 < n < 30 for n in lifted.values()), lifted  # not trivially all equal
