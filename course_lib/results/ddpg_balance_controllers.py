"""How narrow standing under torque control is on ``course/HumanoidBalance-v0``, measured without learning (issue
31, item 1): the StandingPD controller, and what it survives, at the task's control step and at longer ones.

``python -m course_lib.results make ddpg_balance_controllers --local`` plays every controller of
:data:`CONTROLLERS` (seconds stood in :data:`EPISODES` greedy episodes each, seeds 0, 1, ...) and writes
``controllers.json``; :data:`REPORT` is its README's lab report. Lesson 08's section 7 measures StandingPD under
noise and at shorter control steps; these are the questions the learning probes (``ddpg_balance_probes``) raised:
does a longer control step leave any PD standing, does a constant torque hold the weight, and how much does one
bad action cost a controller that stands?
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import gymnasium as gym
import numpy as np

from course_lib.envs.humanoid.balance import StandingPD
from course_lib.results.ddpg_balance import ENV_ID, ZeroTorque
from course_lib.results.grid import Grid
from course_lib.results.protocol import Experiment
from course_lib.training import rollout

EPISODES = 8
KICK_STD = 0.06  # one Gaussian torque kick at the first step, in units of the torque limits
PITCH = np.array([0, 0, 1, 1, 1, 0] * 2, bool)  # hip pitch, knee, ankle pitch of both legs


class ScaledPD(StandingPD):
    """StandingPD with both gains scaled by ``gain``."""

    def __init__(self, gain: float = 1.0):
        super().__init__()
        self.kp, self.kd = self.kp * gain, self.kd * gain


class Scripted:
    """A controller's action plus a scripted disturbance: zero torque for the first ``off`` steps, a Gaussian kick
    of std ``kick`` (units of the torque limits) at the first step, and independent Gaussian noise of std
    ``noise`` on the joints of ``mask`` at every step; clipped to [-1, 1]; seeded by ``reset(seed)``."""

    batched = True

    def __init__(self, policy, off: int = 0, kick: float = 0.0, noise: float = 0.0, mask: np.ndarray | None = None):
        self.policy, self.off, self.kick, self.noise = policy, off, kick, noise
        self.mask = np.ones(12, bool) if mask is None else mask

    def reset(self, seed: int | None) -> None:
        self.rng, self.t = np.random.default_rng(seed), 0

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        a = np.zeros(12) if self.t < self.off else np.asarray(self.policy.act(obs), np.float64)
        if self.t == 0 and self.kick:
            a = a + self.rng.normal(0.0, self.kick, 12)
        if self.noise:
            a = a + self.rng.normal(0.0, self.noise, 12) * self.mask
        self.t += 1
        return np.clip(a, -1.0, 1.0).astype(np.float32)


class Constant:
    """One action at every step."""

    batched = True

    def __init__(self, action: np.ndarray):
        self.action = np.asarray(action, np.float32)

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        return np.broadcast_to(self.action, (*np.shape(obs)[:-1], 12)).copy()


def steady_pd_action(seed: int = 0, steps: int = 100) -> np.ndarray:
    """StandingPD's mean action over the last ``steps`` steps of its episode from ``reset(seed=seed)``: the
    torques that hold the robot's weight in the standing posture."""
    env, pd = gym.make(ENV_ID), StandingPD()
    episode = rollout(pd, env, seed, record=("observations",))
    env.close()
    return pd.act(np.asarray(episode.observations[-steps:])).mean(axis=0)


def held_for(dt: float) -> dict:
    """The task's arguments for a control step of ``dt`` s (physics steps of 2.5 ms, 10 s episodes)."""
    return {"dt": dt, "substeps": int(round(dt / 0.0025)), "horizon": int(round(10 / dt))}


# name -> (the task's arguments, the controller)
CONTROLLERS: dict[str, tuple[dict, Callable[[], object]]] = {
    "zero torque": ({}, ZeroTorque),
    "StandingPD": ({}, StandingPD),
    "StandingPD steady torques held constant": ({}, lambda: Constant(steady_pd_action())),
    "StandingPD kicked once at the start": ({}, lambda: Scripted(StandingPD(), kick=KICK_STD)),
    "zero torque for 5 steps, then StandingPD": ({}, lambda: Scripted(StandingPD(), off=5)),
    "zero torque for 10 steps, then StandingPD": ({}, lambda: Scripted(StandingPD(), off=10)),
    "StandingPD, noise 0.02 on the pitch joints": ({}, lambda: Scripted(StandingPD(), noise=0.02, mask=PITCH)),
    "StandingPD, noise 0.02 on yaw and roll": ({}, lambda: Scripted(StandingPD(), noise=0.02, mask=~PITCH)),
    "StandingPD from starts of init_noise 0.05": ({"init_noise": 0.05}, StandingPD),
    **{f"StandingPD x{gain} at a {dt} s step": (held_for(dt), lambda gain=gain: ScaledPD(gain))
       for dt in (0.02, 0.04) for gain in (1.0, 0.5, 0.25)},
}


def play_controller(name: str, episodes: int) -> dict:
    """The grid's task: seconds stood by controller ``name`` in ``episodes`` episodes (seeds 0, 1, ...)."""
    env_kwargs, make = CONTROLLERS[name]
    env = gym.make(ENV_ID, **env_kwargs)
    dt = env.unwrapped.dt
    stood = [round(rollout(make(), env, seed).length * dt, 3) for seed in range(episodes)]
    env.close()
    return {"stood_s": stood, "horizon_s": round(env.unwrapped.horizon * dt, 3)}


def controller_grid() -> Grid:
    return Grid(play_controller, {name: name for name in CONTROLLERS}, [0],
                lambda name, cell, seed: {"name": name, "episodes": EPISODES}, key="{name}")


REPORT = f"""\
Each controller plays {EPISODES} episodes of the task (seeds 0..{EPISODES - 1}; the arguments in its name: a control
step of 0.02 or 0.04 s holds each torque that long, over physics steps of 2.5 ms), and `controllers.json` records the
seconds each stood, of 10. Disturbances are in units of each joint's torque limit: one Gaussian kick of std
{KICK_STD} added to the first action, or independent Gaussian noise added at every step to the named joints only
(the pitch joints: hip pitch, knee, ankle pitch)."""

EXPERIMENT = Experiment(
    "ddpg_balance_controllers",
    grids=lambda: [controller_grid()],
    summarize=lambda cells: {"controllers.json": {"env_id": ENV_ID, "episodes": EPISODES,
                                                  "controllers": {name: run for name, (run,) in cells.items()}}},
    records=lambda: {"episodes per controller": EPISODES, "environment": ENV_ID},
    report=REPORT,
)


def load(path: Path | None = None) -> dict:
    return EXPERIMENT.load("controllers.json", path)


__all__ = ["CONTROLLERS", "EPISODES", "EXPERIMENT", "REPORT", "Constant", "ScaledPD", "Scripted", "load",
           "play_controller", "steady_pd_action"]
