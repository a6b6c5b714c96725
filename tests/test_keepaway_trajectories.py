"""Keepaway's seeded trajectories stay bit-identical through changes meant only to make the simulator faster.

Each digest hashes, at every decision point of seeded episodes, the true world's full state (every player's
position, velocity, body direction, effort and stamina, the ball's position and velocity, as 64-bit floats) with
the cycle, the deciding keeper, the keepers' order and the end cause. The true-world digests were recorded with the
simulator of commit 03fb6a7, before the speed-ups of issue 16 (profiled rewrites of the hot loops that keep every
floating-point operation and every random draw in the same order), and the speed-ups left them unchanged; the
world-model digests were recorded again when the players' world models began to stop a predicted ball at an
opponent's feet (the keepaway framework's dead reckoning, issue 16), and again when a ball *seen* at an
opponent's feet began to lose its velocity (the framework's calculateStateBall, issue 32). DIGESTS_WORLD_MODELS
pins the world-model mode of every benchmark policy, and 4 vs 3 in both modes, as main 006623d played them before
the world-model mode's speed-ups (issue 32), which left them unchanged: first profiled rewrites in Python, then the
world models and the ball prediction as compiled kernels (numba; ``float_kernels`` keeps CPython's hypot and
x ** 2). A change that alters behaviour on purpose records new digests and says why in its commit.
"""

import hashlib
import struct

import pytest

from course_lib.envs.keepaway import KeepawayEnv, make_policy

DIGESTS = {
    ("hand_coded", False, 20): "46822a856e8718fed09ea84e5e0eb22d0fa4d653f194a581e511fdb9c75b657a",
    ("random", False, 20): "365d25a1a065e01463a13d842e11364ef187ac9cbaeafd6b457c8da6504722d4",
    ("hand_coded_5m", True, 8): "3975fcea454e217561751ccc73447602e9375eb5659950b82fdf6ee75a69c091",
    ("random", True, 8): "4932a297c7c4c0592abf8dce83cdda19c4684e84ef5c60d59f2deeb390d2f082",
}
# the world-model mode (the default) pinned for each benchmark policy before its speed-up (issue 32, item 2):
# recorded on main 006623d; (policy, world_models, episodes, n_keepers)
DIGESTS_WORLD_MODELS = {
    ("always_hold", True, 40, 3): "aec45de1cbf127be3454b1a7498574cef338c0e6d03ecbefa8d3857ea33214bb",
    ("random", True, 40, 3): "b63445c092ddf4244043c56cd51898833b974d7d55141c52c49ae7054f88365b",
    ("hand_coded", True, 30, 3): "021dfbb065a0703b14e193c65c4683ed850387d2c1616b090791b158030ca4b4",
    ("hand_coded", True, 40, 4): "15c55432bed2e1842863e81013dcf1786fb2e3818e95eaaa8d58ebb50c7d9bfd",   # 4 vs 3
    ("hand_coded", False, 40, 4): "18d5a7870505d22f23f030213e2f5bed58ad5f8b677b9e847538348dc13ce3fb",
}


def trajectory_digest(policy_name: str, world_models: bool, episodes: int, n_keepers: int = 3, seed: int = 3) -> str:
    """SHA-256 of the world's state at every decision point of ``episodes`` episodes that follow one another
    (``n_keepers`` vs ``n_keepers - 1``)."""
    env = KeepawayEnv(n_keepers=n_keepers, world_models=world_models)
    policy = make_policy(policy_name, env, seed=seed)
    if callable(getattr(policy, "reset", None)):
        policy.reset(seed)
    digest = hashlib.sha256()

    def record(info):
        s = env._sim
        values = [*s.px, *s.py, *s.vx, *s.vy, *s.body, *s.effort, *s.stamina, s.bx, s.by, s.bvx, s.bvy]
        digest.update(struct.pack(f"{len(values)}d", *values))
        digest.update(repr((info["cycle"], info["keeper"], info["keepers"], info["end_cause"])).encode())

    for e in range(episodes):
        obs, info = env.reset(seed=seed if e == 0 else None)
        record(info)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy.act(obs))
            record(info)
            done = terminated or truncated
    return digest.hexdigest()


@pytest.mark.parametrize("case", list(DIGESTS), ids=lambda c: f"{c[0]}-{'models' if c[1] else 'true world'}")
def test_seeded_trajectories_are_bit_identical_to_the_recorded_ones(case):
    assert trajectory_digest(*case) == DIGESTS[case]


@pytest.mark.parametrize("case", list(DIGESTS_WORLD_MODELS),
                         ids=lambda c: f"{c[0]}-{'models' if c[1] else 'true world'}-{c[3]}v{c[3] - 1}")
def test_world_model_trajectories_are_bit_identical_to_those_before_the_speed_up(case):
    assert trajectory_digest(*case) == DIGESTS_WORLD_MODELS[case]
