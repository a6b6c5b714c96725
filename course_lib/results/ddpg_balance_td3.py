"""Lesson 08's TD3 against DDPG on the cart-pole balance, ``course/CartPoleBalance-v0``: does TD3's critic
overestimate less (Fujimoto, van Hoof & Meger 2018, "Addressing function approximation error in actor-critic
methods"), and does TD3 balance longer?

``python -m course_lib.results make ddpg_balance_td3`` runs :data:`EXPERIMENT`: each of :data:`VARIANTS` for
:data:`SEEDS` seeds of :data:`STEPS` steps (:func:`run_one`), and writes ``td3.json``; :data:`REPORT` is its
README's lab report.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

from course_lib.agents.ddpg import DDPG
from course_lib.results.ddpg_swingup import TD3, value_bias
from course_lib.results.grid import Grid
from course_lib.results.protocol import Experiment, one_torch_thread
from course_lib.training import rollout, train

ENV_ID = "course/CartPoleBalance-v0"
SEEDS = 3
STEPS = 20_000
SETTINGS = dict(critic_learning_starts=1000, actor_learning_starts=1000, actor_lr=1e-3, tau=5e-3)
VARIANTS: dict[str, dict] = {"DDPG": {}, "TD3": TD3}
UPRIGHT_EPISODES, UPRIGHT_SEED = 5, 500  # greedy episodes of seconds_upright (seeds 500..504)
BIAS_EPISODES, BIAS_SEED = 5, 600  # greedy episodes of value_bias (seeds 600..604)


def seconds_upright(policy, episodes: int = UPRIGHT_EPISODES, seed: int = UPRIGHT_SEED) -> float:
    """The mean length in seconds of ``episodes`` greedy balance episodes of ``policy`` (seeds ``seed``,
    ``seed + 1``, ...; :func:`course_lib.training.rollout`): how long it keeps the pole up, 20 s at most."""
    env = gym.make(ENV_ID)
    dt = env.unwrapped.dt
    held = [rollout(policy, env, seed + k).length * dt for k in range(episodes)]
    env.close()
    return float(np.mean(held))


def run_one(variant: dict, seed: int, steps: int) -> dict:
    """One run (the grid's task): DDPG at :data:`SETTINGS` with the ``variant``'s fields, trained for ``steps``
    steps from ``seed``; its greedy balance time ``seconds`` and its critic's ``q``, ``return`` and ``bias``."""
    with one_torch_thread():
        env = gym.make(ENV_ID)
        agent = DDPG(env.observation_space.shape[0], env.action_space.low, env.action_space.high, seed=seed,
                     **SETTINGS, **variant)
        train(agent, env, steps, seed=seed)
        held = seconds_upright(agent, UPRIGHT_EPISODES, UPRIGHT_SEED)
        return {"seconds": round(held, 4), **value_bias(agent, env, BIAS_EPISODES, BIAS_SEED)}


def td3_grid() -> Grid:
    """Run ``"VARIANT seed=S"`` is :func:`run_one` of that variant for :data:`STEPS` steps from seed S."""
    return Grid(run_one, VARIANTS, range(SEEDS),
                lambda name, variant, seed: dict(variant=variant, seed=seed, steps=STEPS))


REPORT = f"""\
Each of DDPG and TD3 (TD3's three changes, `ddpg_swingup.TD3`: clipped double Q, target policy smoothing, the
actor and the targets updated every second critic step) for {SEEDS} seeds of {STEPS} steps at lesson 08's
balance settings (Table A.2's, with learning from step 1000, an actor step of 1e-3 and tau = 5e-3), each final
agent measured: its greedy balance time over {UPRIGHT_EPISODES} episodes (seeds {UPRIGHT_SEED}..) and its first
critic's bias against the discounted return its greedy actor gets over {BIAS_EPISODES} episodes (seeds
{BIAS_SEED}..). Each run takes about 40 s of CPU, too long for all six to train in a notebook sitting on a shared
machine."""

EXPERIMENT = Experiment(
    "ddpg_balance_td3",
    grids=lambda: [td3_grid()],
    summarize=lambda runs: {"td3.json": {"env_id": ENV_ID, "steps": STEPS, "seeds": list(range(SEEDS)),
                                         "settings": SETTINGS, "variants": VARIANTS, "runs": runs}},
    records=lambda: {"seeds": f"0..{SEEDS - 1}", "steps per run": STEPS, "environment": ENV_ID,
                     "torch": "1 thread"},
    report=REPORT,
)


def results_file() -> Path:
    return EXPERIMENT.file("td3.json")


def load(path: Path | None = None) -> dict:
    return EXPERIMENT.load("td3.json", path)


def measured(results: dict, variant: str, key: str) -> list[float]:
    """``key`` (``seconds``, ``q``, ``return`` or ``bias``) of each seed's run of ``variant``."""
    return [run[key] for run in results["runs"][variant]]


__all__ = ["ENV_ID", "EXPERIMENT", "REPORT", "SEEDS", "SETTINGS", "STEPS", "VARIANTS", "load", "measured",
           "results_file", "run_one", "seconds_upright", "td3_grid"]
