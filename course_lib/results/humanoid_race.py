"""Lesson 10's full-size experiment: PPO, TRPO and DDPG on the humanoid's racing track, ``course/HumanoidRace-v0``,
as the humanoid racing thesis ran it (Alexandre Muzio, "Deep Reinforcement Learning Applied to Humanoid
Robots", bachelor's thesis, ITA, 2017, section 6.2, Figures 6.3-6.5: PPO, TRPO and DDPG for 10^6 steps, five
runs each, episode reward and length as mean +- standard deviation over the five runs).

``python -m course_lib.results make humanoid_race`` runs :data:`EXPERIMENT`: :data:`ALGORITHMS` (PPO, then TRPO,
then DDPG, the order the runs are submitted in) for :data:`SEEDS` seeds of :data:`STEPS` steps each
(:func:`race_grid`), and writes ``race.json`` (:func:`race_files`):

- every training episode's return, length, end step and how it ended (finished, left the track, fell, time):
  Figures 6.3 and 6.4 (:func:`binned_episodes`);
- every :data:`EVAL_EVERY` steps, :data:`EVAL_RACES` greedy races (seeds 1000..): finish rate, speed, return;
- the final greedy policy over the 20 seeded races of :data:`FINAL_SEEDS` (the races the baselines run), with
  each race's record and path: finish rate, mean forward speed, mean y, mean |y| and side bias
  (:mod:`course_lib.envs.humanoid.race_stats`): the thesis' 20-trajectory analysis, for every run;
- the two baselines over the same races: the open-loop go-straight controller and the steering reference.

The best PPO run's final policy (by finish rate, then mean return over the 20 races) is
``policy_ppo_best.pt``, a ``GaussianPolicy`` state dict (:func:`load_best_policy`, ``weights_only=True``), with a
short re-evaluation (:data:`CHECK_STEPS` steps of race :data:`CHECK_SEED`) recorded for the test that replays it.
TRPO's runs keep their ``GaussianPolicy`` too (``policy_state`` in the run's cache file).

The settings of the three algorithms and the grid's cost are the README's lab report (:data:`REPORT`).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

from course_lib.agents.ddpg import DDPG
from course_lib.agents.presets import HUMANOID_RACE
from course_lib.agents.ppo import PPO, GaussianPolicy
from course_lib.agents.trpo import TRPO
from course_lib.checkpoints import pack_weights, read_weights, unpack_weights
from course_lib.compare import Claim, compare_findings, compare_value
from course_lib.envs.humanoid.baseline import GoStraightPolicy, SteeringPolicy
from course_lib.envs.humanoid.race import make_race_env as make_env
from course_lib.envs.humanoid.race_stats import ENV_ID, run_race, run_races, summarize
from course_lib.results import grid
from course_lib.results.grid import Grid
from course_lib.results.protocol import Experiment, history_lists, one_torch_thread
from course_lib.training import train

ALGORITHMS: dict[str, dict] = HUMANOID_RACE
SEEDS = 5
STEPS = 1_000_000
PILOT_SEEDS, PILOT_STEPS = 3, 500_000  # the earlier grid, kept in pilot_3x500k/
EVAL_EVERY = 24 * 2048  # 49 152 steps: a whole number of PPO (and TRPO) rollouts, evaluated right after an update
EVAL_RACES = 5
EVAL_SEED = 1000
FINAL_SEEDS = tuple(range(20))
PATH_EVERY = 25  # the final races' paths: one point per 25 steps (0.4 s)
CHECK_SEED, CHECK_STEPS = 0, 300
AGENTS = {"ppo": PPO, "trpo": TRPO, "ddpg": DDPG}
GAUSSIAN = ("ppo", "trpo")  # the algorithms whose runs keep their final GaussianPolicy
THESIS_SPEED, THESIS_Y_MEAN = 0.59, 0.47  # section 6.2: v_mean and y_mean over 20 races of its PPO policy
EARLY_STEPS, END_STEPS = 200_000, 100_000  # the thesis' "first 200000 timesteps"; "the end of training"
TRACK_LENGTH, HORIZON = 18.0, 2000  # the thesis' track and T
QUICK_TRACK_LENGTH, QUICK_HORIZON = 6.0, 1000  # the lesson's live run: a third of the track, 16 s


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
    """A fresh PPO, TRPO or DDPG agent for ``env`` with ``config``'s fields replacing its defaults."""
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm must be one of {sorted(ALGORITHMS)}, got {algorithm!r}")
    return AGENTS[algorithm](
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
    """One training run (the grid's task): one :func:`course_lib.training.train` call of ``steps`` steps from
    ``reset(seed=1000 seed)``, with ``eval_races`` greedy races every ``eval_every`` steps (and at the end) on
    a separate environment, so no training episode is cut; then the final policy over the races
    ``final_seeds``. The last training episode, unfinished at ``steps``, is not in the curves.
    """
    with one_torch_thread():
        env, eval_env = EpisodeEnds(make_env(track_length, horizon)), make_env(track_length, horizon)
        agent = make_agent(algorithm, env, seed, config)
        evals: list[dict] = []

        def race_check(step: int) -> None:
            races = run_races(agent, range(EVAL_SEED, EVAL_SEED + eval_races), eval_env)
            evals.append({"step": step, **summarize(races)})

        history = train(agent, env, steps, seed=1000 * seed, eval_every=eval_every, on_eval=race_check)
        final = run_races(agent, final_seeds, eval_env, path_every=PATH_EVERY)
        result = {
            **history_lists(history, "episode_returns", "episode_lengths", "episode_end_steps"),
            "episode_ends": env.ends,  # one per finished episode
            "evaluations": evals,
            "final": {"summary": summarize(final), "races": final},
        }
        if algorithm in GAUSSIAN:
            result["policy_state"] = pack_weights(agent.policy)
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


def race_grid(algorithms=tuple(ALGORITHMS), seeds: int = SEEDS, steps: int = STEPS) -> Grid:
    """One run per algorithm and seed, keyed ``"ppo seed=0"`` etc., algorithm by algorithm in the order given
    (the order Ray starts them in), each at its settings of :data:`ALGORITHMS`."""
    return Grid(run_one, {name: ALGORITHMS[name] for name in algorithms}, range(seeds),
                lambda name, config, seed: {"algorithm": name, "seed": seed, "steps": steps, "config": config})


def runs(seeds: int = SEEDS, steps: int = STEPS) -> dict[str, dict]:
    """The grid's runs (:func:`race_grid`): run key -> :func:`run_one`'s arguments."""
    return race_grid(seeds=seeds, steps=steps).runs()


def race_files(finished: dict[str, dict], baseline: dict | None = None) -> dict:
    """``race.json``'s content from the finished runs (run key -> result) and the baselines (default:
    :func:`baselines` over the final races, about a minute of CPU), and the best PPO run's policy as
    ``policy_ppo_best.pt`` (a state dict) when a PPO run is finished."""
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
        if state is not None and key.startswith("ppo "):
            ppo[key] = state
        results["runs"][key] = run
    files: dict = {"race.json": results}
    if ppo:
        best = max(ppo, key=lambda key: _rank(results["runs"][key]))
        files["policy_ppo_best.pt"] = unpack_weights(ppo[best])
        results["best_ppo"] = {
            "key": best,
            "check": results["runs"][best]["check"],
            "summary": results["runs"][best]["final"]["summary"],
        }
    return files


def _race_json(cells: dict[str, list[dict]]) -> dict:
    """:func:`race_files` of the finished cells of :func:`race_grid`."""
    key = race_grid().run_key
    return race_files({key(name, seed): run for name, group in cells.items() for seed, run in enumerate(group)})


REPORT = """\
Settings. PPO: `PPOConfig`'s defaults, the thesis' Table A.3 (2048 steps per batch, 10 epochs, minibatch 64,
GAE lambda 0.95, Adam 3e-4, gamma 0.99, clip 0.2). TRPO: Table A.4 (max KL 0.01, GAE lambda 0.98, 1024 steps
per batch), the rest `TRPOConfig`'s defaults, OpenAI Baselines' `trpo_mpi` (its docstring says which).
DDPG: Table A.2's batch 64, actor 1e-4 and critic 1e-3 with gamma 0.99; the thesis' DDPG was OpenAI Baselines'
with adaptive parameter-space noise 0.2, which the course's DDPG does not have, so it explores with
Ornstein-Uhlenbeck action noise (theta 0.15, sigma 0.2, dt the race's 0.016 s); its other settings (networks,
tau, critic L2, when learning starts) are `DDPGConfig`'s defaults, from the humanoid control thesis of lesson
08. All three see the scaled observations (`scale_observations=True`, each variable mapped from its bounds to
[-1, 1]) and act in the normalized action space of the registered environment.

Cost on the course's 2-core machine (CPU time, December 2026): PPO about 850 s per 500 000 steps, DDPG about
2 800 s (one gradient step per environment step), so the 15 runs take about 12.5 CPU hours; the grid's
README records what it took. The earlier, smaller grid (3 seeds of 500 000 steps, PPO and DDPG only) is kept
unchanged in `pilot_3x500k/`."""

EXPERIMENT = Experiment(
    "humanoid_race",
    grids=lambda: [race_grid()],
    summarize=_race_json,
    records=lambda: {
        "seeds": f"0..{SEEDS - 1}",
        "steps per run": STEPS,
        "algorithms": ", ".join(ALGORITHMS),
        "environment": f"{ENV_ID}, scale_observations=True",
        "torch": "1 thread",
    },
    report=REPORT,
)


def finished_runs(cache_dir: Path | None = None) -> dict[str, dict]:
    """The runs of the grid that the cache (default: the committed ``runs/`` folder) already holds: what the
    lesson can show while the grid is still to run."""
    return grid.cached(runs(), Path(cache_dir or EXPERIMENT.folder / "runs"))


def by_algorithm(finished: dict[str, dict]) -> dict[str, list[dict]]:
    """Finished runs keyed ``"NAME seed=S"`` grouped by algorithm, in the order of :data:`ALGORITHMS` and of the
    seeds; an algorithm with no finished run is left out."""
    groups = {
        name: [finished[f"{name} seed={seed}"] for seed in range(SEEDS) if f"{name} seed={seed}" in finished]
        for name in ALGORITHMS
    }
    return {name: group for name, group in groups.items() if group}


def pilot_runs() -> dict[str, dict]:
    """The earlier, smaller grid kept in ``pilot_3x500k/``: PPO and DDPG at the same settings, seeds
    0..:data:`PILOT_SEEDS` - 1 of :data:`PILOT_STEPS` steps (its cache files, read as they are)."""
    params = race_grid(("ppo", "ddpg"), PILOT_SEEDS, PILOT_STEPS).runs()
    return grid.cached(params, EXPERIMENT.folder / "pilot_3x500k" / "runs")


def _rank(run: dict) -> tuple[float, float]:
    summary = run["final"]["summary"]
    return summary["finish_rate"], summary["mean_return"]


def best_run(group: list[dict]) -> dict:
    """The run whose final policy finishes most of the 20 races, then returns most: the one the grid ships."""
    return max(group, key=_rank)


def binned_episodes(run: dict, key: str, steps: int = STEPS, bins: int = 20) -> np.ndarray:
    """Figures 6.3 and 6.4 for one run: the mean ``key`` (``"episode_returns"`` or ``"episode_lengths"``) of
    the training episodes that ended in each of ``bins`` equal spans of the run's ``steps`` steps (NaN for a
    span where none ended)."""
    if key not in ("episode_returns", "episode_lengths"):
        raise ValueError(f"key must be 'episode_returns' or 'episode_lengths', got {key!r}")
    values, ends = np.array(run[key], dtype=float), np.array(run["episode_end_steps"])
    index = np.minimum((ends - 1) * bins // steps, bins - 1)
    return np.array([values[index == i].mean() if np.any(index == i) else np.nan for i in range(bins)])


def end_of_training_return(run: dict, steps: int = STEPS) -> float:
    """Mean return of the training episodes that ended in the last :data:`END_STEPS` steps: the right end of
    the thesis' Figure 6.3."""
    returns, ends = np.array(run["episode_returns"], float), np.array(run["episode_end_steps"])
    return float(returns[ends > steps - END_STEPS].mean())


def episode_lengths_early_and_end(run: dict, steps: int = STEPS) -> tuple[float, float]:
    """Mean length of the training episodes that ended in the first :data:`EARLY_STEPS` steps, and of those that
    ended in the last :data:`END_STEPS` steps of a ``steps``-step run."""
    lengths, ends = np.array(run["episode_lengths"], float), np.array(run["episode_end_steps"])
    return float(lengths[ends <= EARLY_STEPS].mean()), float(lengths[ends > steps - END_STEPS].mean())


def best_algorithm(groups: dict[str, list[dict]], steps: int = STEPS) -> str:
    """Of the algorithms with finished runs, the one whose runs end training with the highest mean return
    (:func:`end_of_training_return`): the thesis analysed the 20 races of its best algorithm's policy."""
    if not groups:
        raise ValueError("best_algorithm needs at least one algorithm with finished runs")
    return max(groups, key=lambda name: np.mean([end_of_training_return(run, steps) for run in groups[name]]))


def final_returns(group: list[dict]) -> list[float]:
    """Each run's final greedy return, the mean over its 20 final races."""
    return [run["final"]["summary"]["mean_return"] for run in group]


def comparison(groups: dict[str, list[dict]], baseline: dict, steps: int = STEPS) -> list[tuple[str, str, str]]:
    """The thesis' findings of section 6.2 judged on the grid's finished runs by :mod:`course_lib.compare`:
    rows of (finding, thesis, verdict with its reason), "not run yet" where the runs are missing.

    ``groups`` maps an algorithm to its finished runs (:func:`by_algorithm`; an algorithm needs two runs to be
    compared), ``baseline`` is :func:`baselines`' output. The group findings form one table, Holm-corrected
    over its rows: PPO against DDPG and against TRPO on the training return at the end (the thesis' Figure 6.3)
    and on the final greedy return; episodes shorter in the first 200 000 steps than in the last 100 000 (PPO
    and TRPO, the thesis' Figure 6.4); the best algorithm's best run finishing more of the 20 races than
    go-straight (per race, the thesis' Figure 6.5). The numeric findings, that run's speed and lateral offset,
    are matched within :data:`course_lib.compare.TOLERANCE`; the thesis does not say whether its y_mean is
    signed, so both readings are judged: the size of our signed mean y (the side follows the walk's drift), and
    our mean |y|."""
    groups = {name: group for name, group in groups.items() if len(group) >= 2}
    measures = {
        "training return at the end": lambda group: [end_of_training_return(run, steps) for run in group],
        "final greedy return": final_returns,
    }
    table: list[tuple[str, str, tuple]] = []  # (finding, thesis, compare_table row or () when not run yet)
    for other in ("ddpg", "trpo"):
        for measure, values in measures.items():
            row = ()
            if "ppo" in groups and other in groups:
                row = (Claim("higher"), values(groups["ppo"]), values(groups[other]))
            table.append((f"PPO better than {other.upper()} ({measure})", "yes, significantly", row))
    for name in ("ppo", "trpo"):
        phases = [episode_lengths_early_and_end(run, steps) for run in groups.get(name, [])]
        row = (Claim("lower", significant=False), [p[0] for p in phases], [p[1] for p in phases]) if phases else ()
        table.append((f"{name.upper()} episodes shorter in the first 200k steps than in the last 100k",
                      "yes (Figure 6.4)", row))
    best_name = best_algorithm(groups, steps).upper() if groups else "the best algorithm"
    best = best_run(groups[best_name.lower()]) if groups else None
    row = ()
    if best is not None:
        row = (Claim("higher", significant=False), [float(r["finished"]) for r in best["final"]["races"]],
               [float(r["finished"]) for r in baseline["go straight"]["races"]])
    table.append((f"{best_name}'s best run finishes more of the 20 races than go-straight", "yes (Figure 6.5)", row))
    judged = {found["finding"]: str(found["verdict"]) for found in compare_findings([r for r in table if r[2]])}
    rows = [(finding, thesis, judged.get(finding, "not run yet")) for finding, thesis, _ in table]
    for finding, source, key in (("mean forward speed (m/s)", THESIS_SPEED, "mean_forward_speed"),
                                 ("y_mean read as signed: |mean y| (m)", THESIS_Y_MEAN, "mean_y"),
                                 ("y_mean read as unsigned: mean |y| (m)", THESIS_Y_MEAN, "mean_abs_y")):
        verdict = "not run yet" if best is None else str(compare_value(abs(best["final"]["summary"][key]), source))
        rows.append((f"{finding}, {best_name}'s best run", f"{source}", verdict))
    return rows


def results_file() -> Path:
    return EXPERIMENT.file("race.json")


def load(path: Path | None = None) -> dict:
    return EXPERIMENT.load("race.json", path)


def policy_from_state(state: bytes | str, algorithm: str = "ppo", config: dict | None = None) -> GaussianPolicy:
    """A race ``GaussianPolicy`` from a saved state dict (its bytes, or the base64 text a run's result holds) of
    a PPO or TRPO run at ``config`` (default: the grid's, :data:`ALGORITHMS`), whose hidden widths it needs."""
    if algorithm not in GAUSSIAN:
        raise ValueError(f"algorithm must be one of {GAUSSIAN} (the ones with a GaussianPolicy), got {algorithm!r}")
    settings = AGENTS[algorithm].config_class(**(ALGORITHMS[algorithm] if config is None else config))
    env = make_env()
    policy = GaussianPolicy(env.observation_space.shape[0], env.action_space.low, env.action_space.high,
                            settings.hidden, settings.log_std_init, settings.normalize_obs)
    env.close()
    policy.load_state_dict(read_weights(state))
    return policy


def load_best_policy(folder: Path | None = None) -> GaussianPolicy:
    """The shipped best PPO policy (``policy_ppo_best.pt``), ready to race with ``make_env()``."""
    return policy_from_state((Path(folder or results_file().parent) / "policy_ppo_best.pt").read_bytes())


__all__ = [
    "ALGORITHMS",
    "EXPERIMENT",
    "REPORT",
    "SEEDS",
    "STEPS",
    "EpisodeEnds",
    "baselines",
    "best_algorithm",
    "best_run",
    "binned_episodes",
    "by_algorithm",
    "check_race",
    "comparison",
    "end_of_training_return",
    "episode_lengths_early_and_end",
    "final_returns",
    "finished_runs",
    "load",
    "load_best_policy",
    "pilot_runs",
    "make_env",
    "policy_from_state",
    "race_files",
    "race_grid",
    "results_file",
    "run_one",
    "runs",
]
