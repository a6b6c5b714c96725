"""Does the critic's precision on ``course/HumanoidBalance-v0`` depend on the reward's scale? (issue 31, item 1.)

The thesis' reward is small, dt (1 - 0.1 |a|) = about 0.01 a step, so the values a critic must tell apart are a
few hundredths, while Adam moves every weight by about its step size whatever the loss's scale. This measures
that without a learning run: DDPG's critic (Table A.2: 100-100 ReLU, Adam, critic regularisation 1e-2) regresses
``c G`` on (state, action) pairs of falls it did not choose, where G is the discounted return-to-go (gamma 0.99)
of episodes of the StandingPD controller with Gaussian torque noise (it falls within about a second), and is
scored on held-out episodes in the task's units (``Q / c`` against G).

``python -m course_lib.results make ddpg_balance_critic --local`` fits each cell of :data:`CELLS` and writes
``critic.json``; :data:`REPORT` is its README's lab report.
"""

from __future__ import annotations

import functools
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from course_lib.agents.ddpg import Critic, DDPGConfig, l2_penalty
from course_lib.envs.humanoid.balance import StandingPD
from course_lib.results.ddpg_balance import ENV_ID
from course_lib.results.grid import Grid
from course_lib.results.protocol import Experiment, one_torch_thread
from course_lib.returns import discounted_cumsum

TORQUE_SCALE = 0.2  # the probes' action units
NOISES = (0.1, 0.3)  # the noise's std in those units, episode by episode in turn
DATA_STEPS = 20_000
TEST_FRACTION = 0.2  # the last fifth of the episodes are held out
FIT_STEPS = 10_000
SEED = 0
# name -> (reward scale c, Adam's step)
CELLS: dict[str, tuple[float, float]] = {"c = 1, step 1e-3": (1.0, 1e-3), "c = 100, step 1e-3": (100.0, 1e-3),
                                         "c = 1, step 1e-4": (1.0, 1e-4)}


@functools.lru_cache(maxsize=2)
def fall_data(seed: int, steps: int) -> tuple[np.ndarray, ...]:
    """``steps`` transitions of StandingPD plus Gaussian noise on the task (actions in units of
    :data:`TORQUE_SCALE`): standardised observations, actions, discounted returns-to-go, episode numbers."""
    env, pd, rng = gym.make(ENV_ID, torque_scale=TORQUE_SCALE), StandingPD(), np.random.default_rng(seed)
    obs_all, act_all, g_all, ep_all = [], [], [], []
    episode = 0
    while sum(len(a) for a in act_all) < steps:
        obs, _ = env.reset(seed=seed * 100_000 + episode)
        noise, seen, acts, rewards = NOISES[episode % len(NOISES)], [], [], []
        while True:
            a = np.clip(pd.act(obs) / TORQUE_SCALE + rng.normal(0.0, noise, 12), -1, 1).astype(np.float32)
            seen.append(obs), acts.append(a)
            obs, r, terminated, truncated, _ = env.step(a)
            rewards.append(r)
            if terminated or truncated:
                break
        obs_all += seen
        act_all.append(np.array(acts))
        g_all.append(discounted_cumsum(np.array(rewards), DDPGConfig().gamma))
        ep_all.append(np.full(len(acts), episode))
        episode += 1
    env.close()
    obs = np.asarray(obs_all, np.float64)
    obs = ((obs - obs.mean(axis=0)) / np.maximum(obs.std(axis=0), 1e-3)).astype(np.float32)
    return obs, np.concatenate(act_all), np.concatenate(g_all).astype(np.float32), np.concatenate(ep_all)


def fit(reward_scale: float, lr: float, seed: int, steps: int = FIT_STEPS, data_steps: int = DATA_STEPS) -> dict:
    """The grid's task: the critic regresses ``reward_scale * G`` for ``steps`` Adam steps of ``lr`` (batches of
    64, critic regularisation 1e-2 as in DDPG); on the held-out episodes, in the task's units: the RMS error of
    ``Q / c`` against G, that error over G's std, and the rank correlation of Q with G."""
    obs, actions, g, episodes = fall_data(seed, data_steps)
    test = episodes >= np.quantile(episodes, 1 - TEST_FRACTION)
    cfg = DDPGConfig()
    rng = np.random.default_rng(seed)
    with one_torch_thread():
        torch.manual_seed(seed)
        critic = Critic(obs.shape[1], actions.shape[1], cfg.critic_hidden)
        optimizer = torch.optim.Adam(critic.parameters(), lr=lr)
        x, a, y = (torch.from_numpy(v) for v in (obs, actions, reward_scale * g))
        train = np.flatnonzero(~test)
        for _ in range(steps):
            i = torch.from_numpy(rng.choice(train, cfg.batch_size))
            loss = (critic(x[i], a[i]) - y[i]).pow(2).mean() + cfg.critic_l2 * l2_penalty(critic)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        with torch.no_grad():
            q = critic(x[test], a[test]).numpy() / reward_scale
    err = float(np.sqrt(np.mean((q - g[test]) ** 2)))
    ranks = [np.argsort(np.argsort(v)) for v in (q, g[test])]
    return {"rmse": round(err, 5), "relative_rmse": round(err / float(g[test].std()), 4),
            "rank_correlation": round(float(np.corrcoef(*ranks)[0, 1]), 4), "g_std": round(float(g[test].std()), 5),
            "transitions": int(len(g)), "held_out": int(test.sum())}


def critic_grid() -> Grid:
    return Grid(fit, CELLS, [SEED], lambda name, cell, seed: {"reward_scale": cell[0], "lr": cell[1], "seed": seed},
                key="{name}")


REPORT = f"""\
{DATA_STEPS} transitions of StandingPD with Gaussian torque noise (std {NOISES[0]} and {NOISES[1]} of
{TORQUE_SCALE} of the torque limits, episode by episode in turn), observations standardised; the last
{TEST_FRACTION:.0%} of the episodes held out. Each cell fits a fresh Table A.2 critic to c G for {FIT_STEPS} steps
(seed {SEED}) and scores Q / c against G on the held-out episodes: RMS error, that error over G's std (1 = no
better than predicting the mean) and the rank correlation."""

EXPERIMENT = Experiment(
    "ddpg_balance_critic",
    grids=lambda: [critic_grid()],
    summarize=lambda cells: {"critic.json": {"env_id": ENV_ID, "cells": {k: {"reward_scale": CELLS[k][0],
                                                                               "lr": CELLS[k][1], **run}
                                                                           for k, (run,) in cells.items()}}},
    records=lambda: {"seed": SEED, "fit steps": FIT_STEPS, "environment": ENV_ID, "torch": "1 thread"},
    report=REPORT,
)


def load(path: Path | None = None) -> dict:
    return EXPERIMENT.load("critic.json", path)


__all__ = ["CELLS", "EXPERIMENT", "REPORT", "fall_data", "fit", "load"]
