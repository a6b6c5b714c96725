"""Lesson 10's full-size experiment: PPO against DDPG on the humanoid's racing track, ``course/HumanoidRace-v0``,
as the humanoid racing thesis ran it (Alexandre Muzio, "Deep Reinforcement Learning Applied to Humanoid
Robots", bachelor's thesis, ITA, 2017, section 6.2, Figures 6.3-6.5: PPO, TRPO and DDPG for 10^6 steps, five
runs each).

``python -m course_lib.results make humanoid_race`` trains :data:`ALGORITHMS` for :data:`SEEDS` seeds of
:data:`STEPS` steps each, on Ray, each run cached under ``runs/`` as it finishes (an interrupted grid resumes),
and writes ``race.json``:

- every training episode's return, length, end step and how it ended (finished, left the track, fell, time);
- every :data:`EVAL_EVERY` steps, :data:`EVAL_RACES` greedy races (seeds 1000..): finish rate, speed, return;
- the final greedy policy over the 20 seeded races of :data:`FINAL_SEEDS` (the races the baselines run), with
  each race's record and path: finish rate, mean forward speed, mean y, mean |y| and side bias
  (:mod:`course_lib.envs.humanoid.race_stats`);
- the two baselines over the same races: the open-loop go-straight controller and the steering reference.

The best PPO run's final policy (by finish rate, then mean return over the 20 races) is
``policy_ppo_best.pt``, a ``GaussianPolicy`` state dict (:func:`load_best_policy`, ``weights_only=True``), with a
short re-evaluation (:data:`CHECK_STEPS` steps of race :data:`CHECK_SEED`) recorded for the test that replays it.

Size: 3 seeds of 500 000 steps per algorithm, against the thesis' five runs of 10^6, so that the grid fits about
two hours of a 2-core machine. Measured on the course's 2-core machine under load (CPU time, December 2026, the
runs' cached timings): a PPO run took 800-890 s (about 1.7 ms per step with its evaluations), a DDPG run
2560-3050 s (about 5-6 ms per step: one gradient step per environment step); the whole grid 10 740 s of CPU.

Settings, the thesis' Appendix A: PPO with ``PPOConfig``'s defaults (2048 steps per batch, 10 epochs,
minibatch 64, GAE lambda 0.95, Adam 3e-4, gamma 0.99, clip 0.2); DDPG with ``DDPGConfig``'s defaults for batch 64,
actor 1e-4, critic 1e-3, gamma 0.99, but Ornstein-Uhlenbeck action noise (theta 0.15, sigma 0.2, dt the race's
0.016 s) instead of the thesis' parameter-space noise 0.2, which the course's DDPG does not have. Both see
the scaled observations (``scale_observations=True``, each variable mapped from its bounds to [-1, 1]) and
act in the normalized action space of the registered environment.
"""

from __future__ import annotations

import base64
import io
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from course_lib.agents.ddpg import DDPG
from course_lib.agents.ppo import PPO, GaussianPolicy
from course_lib.envs.humanoid.baseline import GoStraightPolicy, SteeringPolicy
from course_lib.envs.humanoid.race_stats import ENV_ID, run_race, run_races, summarize
from course_lib.envs.humanoid.task import HumanoidTaskConfig
from course_lib.metrics import mean_ci, welch_t_test
from course_lib.results import RESULTS_DIR, grid
from course_lib.training import train

ALGORITHMS: dict[str, dict] = {"ppo": {}, "ddpg": {"noise_dt": 0.016}}
SEEDS = 3
STEPS = 500_000
EVAL_EVERY = 24 * 2048  # 49 152 steps: a whole number of PPO rollouts, so training resumes on an empty one
EVAL_RACES = 5
EVAL_SEED = 1000
FINAL_SEEDS = tuple(range(20))
PATH_EVERY = 25  # the final races' paths: one point per 25 steps (0.4 s)
CHECK_SEED, CHECK_STEPS = 0, 300
THESIS_SPEED, THESIS_Y_MEAN = 0.59, 0.47  # section 6.2: v_mean and y_mean over 20 races of its PPO policy
EARLY_STEPS, END_STEPS = 200_000, 100_000  # the thesis' "first 200000 timesteps"; "the end of training"
TRACK_LENGTH, HORIZON = 18.0, 2000  # the thesis' track and T
QUICK_TRACK_LENGTH, QUICK_HORIZON = 6.0, 1000  # the lesson's live run: a third of the track, 16 s


def make_env(
    track_length: float = TRACK_LENGTH, horizon: int = HORIZON, render_mode: str | None = None
) -> gym.Env:
    """The race as the agents see it: normalized actions (the registered default), scaled observations."""
    return gym.make(
        ENV_ID,
        scale_observations=True,
        track_length=track_length,
        config=HumanoidTaskConfig(horizon=horizon),
        render_mode=render_mode,
    )


class EpisodeEnds(gym.Wrapper):
    """Records how each episode ends: ``"finished"``, ``"left"`` (the track), ``"fell"`` or ``"time"``."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.ends: list[str] = []

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            self.ends.append(
                "finished"
                if info["finished"]
                else "left"
                if info["left_track"]
                else "fell"
                if info["fell"]
                else "time"
            )
        return obs, reward, terminated, truncated, info


def make_agent(algorithm: str, env: gym.Env, seed: int, config: dict):
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm must be one of {sorted(ALGORITHMS)}, got {algorithm!r}")
    agent_class = PPO if algorithm == "ppo" else DDPG
    return agent_class(
        env.observation_space.shape[0], env.action_space.low, env.action_space.high, seed=seed, **config
    )


def run_one(
    algorithm: str,
    seed: int,
    steps: int,
    config: dict,
    track_length: float = TRACK_LENGTH,
    horizon: int = HORIZON,
    eval_every: int = EVAL_EVERY,
    eval_races: int = EVAL_RACES,
    final_seeds: list[int] | tuple[int, ...] = FINAL_SEEDS,
) -> dict:
    """One training run (the grid's task): ``steps`` steps in blocks of ``eval_every``, each block followed by
    ``eval_races`` greedy races; then the final policy over the races ``final_seeds``.

    Each block is one :func:`course_lib.training.train` call seeded ``1000 seed + block``: it starts with a fresh
    episode (the last, unfinished episode of the block before is dropped from the curves; for PPO the
    rollout is empty at a block's end, since ``eval_every`` is a multiple of its 2048 steps).
    """
    torch.set_num_threads(1)
    env, eval_env = EpisodeEnds(make_env(track_length, horizon)), make_env(track_length, horizon)
    agent = make_agent(algorithm, env, seed, config)
    returns, lengths, end_steps, evals, done, block = [], [], [], [], 0, 0
    while done < steps:
        size = min(eval_every, steps - done)
        history = train(agent, env, size, seed=1000 * seed + block)
        returns += history.episode_returns.tolist()
        lengths += history.episode_lengths.tolist()
        end_steps += (history.episode_end_steps + done).tolist()
        done, block = done + size, block + 1
        races = run_races(agent, range(EVAL_SEED, EVAL_SEED + eval_races), eval_env)
        evals.append({"step": done, **summarize(races)})
    final = run_races(agent, final_seeds, eval_env, path_every=PATH_EVERY)
    result = {
        "episode_returns": returns,
        "episode_lengths": lengths,
        "episode_end_steps": end_steps,
        "episode_ends": env.ends,  # one per recorded episode: the dropped ones never ended
        "evaluations": evals,
        "final": {"summary": summarize(final), "races": final},
    }
    if algorithm == "ppo":
        buffer = io.BytesIO()
        torch.save(agent.policy.state_dict(), buffer)
        result["policy_state"] = base64.b64encode(buffer.getvalue()).decode("ascii")
        result["check"] = check_race(agent.policy, track_length, horizon)
    eval_env.close()
    env.close()
    return result


def check_race(policy, track_length: float = TRACK_LENGTH, horizon: int = HORIZON) -> dict:
    """The short replay a test repeats on a shipped policy: the greedy race ``CHECK_SEED`` cut after
    ``CHECK_STEPS`` steps (``horizon`` at most), its return and the torso's final (x, y)."""
    env = make_env(track_length, min(horizon, CHECK_STEPS))
    record = run_race(policy, env, CHECK_SEED)
    env.close()
    return {
        "seed": CHECK_SEED,
        "steps": record["steps"],
        "return": record["return"],
        "x": record["x"],
        "y": record["y"],
    }


def baselines(seeds=FINAL_SEEDS, track_length: float = TRACK_LENGTH, horizon: int = HORIZON) -> dict:
    """The go-straight controller and the steering reference over the races ``seeds``: summary and races."""
    env = make_env(track_length, horizon)
    out = {}
    for name, policy in (
        ("go straight", GoStraightPolicy.for_env(env)),
        ("steering", SteeringPolicy.for_env(env)),
    ):
        races = run_races(policy, seeds, env, path_every=PATH_EVERY)
        out[name] = {"summary": summarize(races), "races": races}
    env.close()
    return out


def runs(seeds: int = SEEDS, steps: int = STEPS) -> dict[str, dict]:
    """The grid: one run per algorithm and seed, keyed ``"ppo seed=0"`` etc."""
    return {
        f"{name} seed={seed}": {"algorithm": name, "seed": seed, "steps": steps, "config": config}
        for name, config in ALGORITHMS.items()
        for seed in range(seeds)
    }


def assemble(finished: dict[str, dict], out_dir: Path, baseline: dict | None = None) -> dict:
    """``race.json``'s content from the finished runs and the baselines (default: :func:`baselines` over the
    final races, about a minute of CPU); writes the best PPO policy's state dict to
    ``out_dir/policy_ppo_best.pt`` when a PPO run is finished."""
    results = {
        "env_id": ENV_ID,
        "env": {
            "scale_observations": True,
            "normalized_actions": True,
            "track_length": TRACK_LENGTH,
            "horizon": HORIZON,
        },
        "steps": STEPS,
        "seeds": list(range(SEEDS)),
        "algorithms": ALGORITHMS,
        "eval_every": EVAL_EVERY,
        "eval_races": EVAL_RACES,
        "final_seeds": list(FINAL_SEEDS),
        "baselines": baselines() if baseline is None else baseline,
        "runs": {},
        "missing": [key for key in runs() if key not in finished],
    }
    ppo = {}
    for key, run in finished.items():
        run = dict(run)
        state = run.pop("policy_state", None)
        if state is not None:
            ppo[key] = state
        results["runs"][key] = run
    if ppo:
        best = max(ppo, key=lambda key: _rank(results["runs"][key]))
        (Path(out_dir) / "policy_ppo_best.pt").write_bytes(base64.b64decode(ppo[best]))
        results["best_ppo"] = {
            "key": best,
            "check": results["runs"][best]["check"],
            "summary": results["runs"][best]["final"]["summary"],
        }
    return results


def make(out_dir: Path, **options) -> dict:
    """Run (or resume) the grid, caching each run under ``out_dir/runs/``; write ``race.json`` and the best PPO
    policy."""
    out_dir = Path(out_dir)
    cache_dir = options.pop("cache_dir", None) or out_dir / "runs"
    finished = grid.run_grid(run_one, runs(), cache_dir, **options)
    results = assemble(finished, out_dir)
    (out_dir / "race.json").write_text(json.dumps(results, indent=1), encoding="utf-8")
    return {
        "seeds": f"0..{SEEDS - 1}",
        "steps per run": STEPS,
        "algorithms": ", ".join(ALGORITHMS),
        "environment": f"{ENV_ID}, scale_observations=True",
        "torch": "1 thread",
        "runs": grid.timing_summary(cache_dir),
    }


def finished_runs(cache_dir: Path | None = None) -> dict[str, dict]:
    """The runs of the grid that the cache (default: the committed ``runs/`` folder) already holds: what the
    lesson can show while the grid is still to run."""
    return grid.cached(runs(), Path(cache_dir or results_file().parent / "runs"))


def _rank(run: dict) -> tuple[float, float]:
    summary = run["final"]["summary"]
    return summary["finish_rate"], summary["mean_return"]


def best_run(group: list[dict]) -> dict:
    """The run whose final policy finishes most of the 20 races, then returns most: the one the grid ships."""
    return max(group, key=_rank)


def episode_lengths_early_and_end(run: dict, steps: int = STEPS) -> tuple[float, float]:
    """Mean length of the training episodes that ended in the first :data:`EARLY_STEPS` steps, and of those that
    ended in the last :data:`END_STEPS` steps of a ``steps``-step run."""
    lengths, ends = np.array(run["episode_lengths"], float), np.array(run["episode_end_steps"])
    return float(lengths[ends <= EARLY_STEPS].mean()), float(lengths[ends > steps - END_STEPS].mean())


def comparison(groups: dict[str, list[dict]], baseline: dict, steps: int = STEPS) -> list[tuple[str, str, str, str]]:
    """The thesis' findings of section 6.2 beside the grid's: rows of (finding, thesis, ours, agree?).

    ``groups`` maps an algorithm to its finished runs (all seeds, or it counts as not run), ``baseline`` is
    :func:`baselines`' output. The thesis analysed one PPO policy's 20 races; ours are the best run's
    (:func:`best_run`), with every seed's figure beside it. PPO against DDPG compares the final greedy returns
    per seed, mean +- 95 % CI and Welch's t-test (agree only if PPO is higher and p < 0.05)."""
    ppo, ddpg = groups.get("ppo"), groups.get("ddpg")
    rows = []
    if ppo and ddpg and len(ppo) > 1 and len(ddpg) > 1:
        a, b = ([r["final"]["summary"]["mean_return"] for r in g] for g in (ppo, ddpg))
        (ma, ha), (mb, hb) = mean_ci(a), mean_ci(b)
        _, p = welch_t_test(a, b)
        if ma > mb:
            agree = "yes" if p < 0.05 else f"direction only (p = {p:.3f})"
        else:
            agree = "no, DDPG better" if p < 0.05 else f"no, no clear difference (p = {p:.3f})"
        rows.append(("PPO better than DDPG (final greedy return)", "yes, clearly",
                     f"{ma:.0f} +- {ha:.0f} vs {mb:.0f} +- {hb:.0f}, p = {p:.3f}", agree))
    else:
        rows.append(("PPO better than DDPG (final greedy return)", "yes, clearly", "not run yet", "-"))
    if not ppo:
        for finding, thesis in (("PPO episodes shorter in the first 200k steps", "yes"),
                                ("PPO beats go-straight (finish rate)", "yes"), ("mean forward speed", "0.59 m/s"),
                                ("mean lateral offset", "0.47 m"), ("biased to one side", "yes")):
            rows.append((finding, thesis, "not run yet", "-"))
        return rows
    phases = [episode_lengths_early_and_end(run, steps) for run in ppo]
    shorter = sum(early < end for early, end in phases)
    rows.append(("PPO episodes shorter in the first 200k steps", "yes",
                 "; ".join(f"{early:.0f} vs {end:.0f}" for early, end in phases) + " steps (early vs end)",
                 "yes" if shorter == len(ppo) else "no" if shorter == 0 else f"{shorter} of {len(ppo)} seeds"))
    finish = [r["final"]["summary"]["finish_rate"] for r in ppo]
    straight = baseline["go straight"]["summary"]["finish_rate"]
    beats = sum(f > straight for f in finish)
    rows.append(("PPO beats go-straight (finish rate)", "yes",
                 ", ".join(f"{f:.2f}" for f in finish) + f" vs {straight:.2f}",
                 "yes" if beats == len(ppo) else "no" if beats == 0 else f"{beats} of {len(ppo)} seeds"))
    best = best_run(ppo)["final"]["summary"]
    speed = best["mean_forward_speed"]
    rows.append(("mean forward speed (best PPO)", f"{THESIS_SPEED} m/s", f"{speed:.2f} m/s",
                 "yes" if abs(speed - THESIS_SPEED) <= 0.1 else "no, faster" if speed > THESIS_SPEED else "no, slower"))
    offset, ours = best["mean_abs_y"], f"{best['mean_abs_y']:.2f} m (mean y {best['mean_y']:+.2f})"
    rows.append(("mean lateral offset |y| (best PPO)", f"{THESIS_Y_MEAN} m", ours,
                 "yes" if abs(offset - THESIS_Y_MEAN) <= 0.15 else "no"))
    biases = [r["final"]["summary"]["side_bias"] for r in ppo]
    rows.append(("biased to one side (side bias, best PPO)", "yes", f"{best['side_bias']:+.2f} (seeds: "
                 + ", ".join(f"{b:+.2f}" for b in biases) + ")", "yes" if abs(best["side_bias"]) >= 0.5 else "no"))
    return rows


def results_file() -> Path:
    return RESULTS_DIR / "humanoid_race" / "race.json"


def load(path: Path | None = None) -> dict:
    return json.loads(Path(path or results_file()).read_text(encoding="utf-8"))


def policy_from_state(state: bytes | str) -> GaussianPolicy:
    """A race ``GaussianPolicy`` from a saved state dict: its bytes, or the base64 text a run's result holds."""
    data = base64.b64decode(state) if isinstance(state, str) else state
    env = make_env()
    policy = GaussianPolicy(env.observation_space.shape[0], env.action_space.low, env.action_space.high)
    env.close()
    policy.load_state_dict(torch.load(io.BytesIO(data), weights_only=True))
    return policy


def load_best_policy(folder: Path | None = None) -> GaussianPolicy:
    """The shipped best PPO policy (``policy_ppo_best.pt``), ready to race with ``make_env()``."""
    return policy_from_state((Path(folder or results_file().parent) / "policy_ppo_best.pt").read_bytes())


__all__ = [
    "ALGORITHMS",
    "SEEDS",
    "STEPS",
    "EpisodeEnds",
    "assemble",
    "baselines",
    "best_run",
    "check_race",
    "comparison",
    "episode_lengths_early_and_end",
    "finished_runs",
    "load",
    "load_best_policy",
    "make",
    "make_env",
    "policy_from_state",
    "results_file",
    "run_one",
    "runs",
]
