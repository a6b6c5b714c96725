"""Humanoid benchmark: ``python -m course_lib.bench humanoid [--runs N] [--steps N] [--seed S]``.

Prints three figures for the course's walking humanoid (see ``course_lib.envs.humanoid``):

1. throughput: ``course/HumanoidRace-v0`` steps per second in this process (one core: pybullet's DIRECT mode and
   the walking engine are single-threaded), walking engine included, under random commands with resets on
   termination; target at least 500 steps/s so that a 1e6-step training run takes well under an hour;
2. top speed: the path speed of the torso under the constant maximum command (0.8, 0, 0) over a 2000-step
   episode, after the ramp-up, and the distance covered (the race needs 18 m in 2000 steps, 0.5625 m/s);
3. the open-loop "go straight" controller on the race over ``--runs`` seeded episodes: finish rate, mean forward
   speed (x at the end / episode time), mean |y| over all steps, leave and fall rates. The thesis (Muzio, *Deep
   Reinforcement Learning Applied to Humanoid Robots*, 2017) reports its PPO policy at about 0.59 m/s with mean
   lateral offset about 0.47 and shows the open-loop controller drifting;
4. the same figures for a hand-written steering reference (full speed, turn against yaw and lateral offset),
   which shows that steering is what the open-loop controller lacks.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from course_lib.envs.bullet import pybullet
from course_lib.envs.humanoid.baseline import GoStraightPolicy
from course_lib.envs.humanoid.race import HumanoidRaceEnv
from course_lib.envs.humanoid.sim import HumanoidSim
from course_lib.envs.humanoid.task import HumanoidTaskConfig


def throughput(steps: int, seed: int) -> dict[str, float]:
    """Race-env steps per second under random actions (a new random action every 10 steps), resetting as needed."""
    env = HumanoidRaceEnv()
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    action = np.zeros(3, dtype=np.float32)
    episodes = 1
    start = time.perf_counter()
    for k in range(steps):
        if k % 10 == 0:
            action = rng.uniform(env.command_low, env.command_high).astype(np.float32)
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
            episodes += 1
    elapsed = time.perf_counter() - start
    env.close()
    return {"steps_per_s": steps / elapsed, "episodes": episodes, "seconds": elapsed}


def top_speed(seed: int, steps: int = 2000) -> dict[str, float]:
    """Path speed of the torso at the maximum forward command, averaged after the first 500 steps."""
    sim = HumanoidSim()
    state = sim.reset(seed=seed)
    command = (sim.engine.params.limits[0][1], 0.0, 0.0)
    positions = [state.position[:2].copy()]
    fell, fall_height = False, HumanoidTaskConfig().fall_height
    for _ in range(steps):
        state = sim.step(command)
        positions.append(state.position[:2].copy())
        fell = fell or state.position[2] < fall_height
    sim.close()
    p = np.array(positions)
    segment = np.hypot(*np.diff(p, axis=0).T)
    dt = sim.dt
    return {"command": command[0], "steady_speed": segment[500:].sum() / ((steps - 500) * dt),
            "distance": segment.sum(), "x": p[-1, 0], "fell": fell}


class SteeringReference:
    """A hand-written closed-loop reference, not a learned policy: full speed, u_theta = -1.5 yaw - 0.8 y.

    A fixed policy of the course's contract (``course_lib.training.Policy``): ``act(obs, explore=False)``
    ignores ``explore`` and, with ``batched = True``, takes one race observation (7,) or a batch (B, 7).
    """

    batched = True

    def __init__(self, low: np.ndarray, high: np.ndarray) -> None:
        self.low, self.high = low, high

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        y, yaw = obs[..., 1], obs[..., 3]
        command = np.stack([np.full_like(y, self.high[0]), np.zeros_like(y), -1.5 * yaw - 0.8 * y], axis=-1)
        return np.clip(command, self.low, self.high).astype(np.float32)


def race_runs(make_policy, runs: int) -> dict[str, float]:
    """Episodes of ``course/HumanoidRace-v0`` for seeds 0 .. runs-1 with ``make_policy(env).act(obs)``."""
    env = HumanoidRaceEnv()
    policy = make_policy(env)
    finished, left, fell, speeds, abs_y = [], [], [], [], []
    for seed in range(runs):
        obs, _ = env.reset(seed=seed)
        steps = 0
        while True:
            obs, _, terminated, truncated, info = env.step(policy.act(obs))
            steps += 1
            abs_y.append(abs(float(obs[1])))
            if terminated or truncated:
                break
        finished.append(info["finished"])
        left.append(info["left_track"])
        fell.append(info["fell"])
        speeds.append(float(obs[0]) / (steps * env.dt))
    env.close()
    return {"finish_rate": float(np.mean(finished)), "mean_forward_speed": float(np.mean(speeds)),
            "mean_abs_y": float(np.mean(abs_y)), "leave_rate": float(np.mean(left)),
            "fall_rate": float(np.mean(fell))}


def _race_line(name: str, runs: int, r: dict[str, float]) -> str:
    return (f"{name}, {runs} runs (seeds 0..{runs - 1}): finish rate {r['finish_rate']:.2f}, mean forward speed "
            f"{r['mean_forward_speed']:.3f} m/s, mean |y| {r['mean_abs_y']:.2f} m, leave rate "
            f"{r['leave_rate']:.2f}, fall rate {r['fall_rate']:.2f}")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m course_lib.bench humanoid", description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=20, help="open-loop race episodes (default 20)")
    parser.add_argument("--steps", type=int, default=5000, help="steps for the throughput figure (default 5000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the throughput and top-speed runs")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.steps < 1:
        parser.error(f"--runs and --steps must be >= 1, got {args.runs} and {args.steps}")
    print(f"humanoid benchmark: {platform.processor() or platform.machine()}, python {platform.python_version()}, "
          f"pybullet API {pybullet.getAPIVersion()}, {time.strftime('%Y-%m-%d %H:%M')}")

    t = throughput(args.steps, args.seed)
    verdict = "meets" if t["steps_per_s"] >= 500 else f"BELOW by {500 - t['steps_per_s']:.0f} steps/s"
    print(f"throughput: {t['steps_per_s']:.0f} env steps/s on one core (target >= 500: {verdict}); "
          f"{args.steps} steps, {t['episodes']} episodes, {t['seconds']:.1f} s")

    s = top_speed(args.seed)
    need = 18.0 / (2000 * 0.016)
    print(f"top speed: {s['steady_speed']:.3f} m/s path speed at u_x = {s['command']:.1f} (after the ramp); "
          f"{s['distance']:.1f} m covered in 2000 steps, x = {s['x']:.1f} m, fell: {s['fell']} "
          f"(the race needs {need:.4f} m/s on average)")

    print(_race_line("open-loop go-straight", args.runs, race_runs(lambda env: GoStraightPolicy(), args.runs)))
    steer = race_runs(lambda env: SteeringReference(env.command_low, env.command_high), args.runs)
    print(_race_line("steering reference (yaw and y feedback)", args.runs, steer))
    return 0
