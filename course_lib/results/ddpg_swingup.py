"""Lesson 08's experiments: DDPG on the pybullet cart-pole swing-up, ``course/CartPoleSwingUp-v0``, as the
humanoid control thesis ran them (Silvestr Stanko, bachelor's thesis "Neural networks for humanoid robot
control", Czech Technical University in Prague, 2016, sections 5.2-5.5, Figures 5.1, 5.2, 5.5 and 5.7).

``python -m course_lib.results make ddpg_swingup`` runs :data:`EXPERIMENT`: DDPG in every cell of :data:`CELLS`
for :data:`SEEDS` seeds (a cell of :data:`CELL_SEEDS` on its own) of :data:`STEPS` steps (:func:`run_one`), on
Ray, and writes ``swingup.json`` (:func:`swingup_files`): every episode's return and length, a greedy evaluation
of :data:`EVAL_EPISODES` episodes every :data:`EVAL_EVERY` steps, and the critic's mean predicted value
``Q(s, a)`` on its minibatches (averaged over every :data:`Q_EVERY` updates: the diagnostic of a critic that
diverges). Each seed's final actor of the cells in :data:`KEEP_ACTORS` is kept (:func:`actor_file`) so that the
lesson can show the learned swing without training. ``make ddpg_swingup --finished`` writes the files from the
cells the cache has finished while the grid still runs; :data:`REPORT` is the README's lab report.

Every cell is DDPGConfig's defaults (the thesis' Table A.2: actor 50-50, critic 100-100, Adam, OU noise with
theta 0.15 and sigma 0.2, uniform replay, critic and actor learning from 1e4 and 3e4 steps) with one change:

- ``sgd``: plain SGD at the same step sizes (Figure 5.1);
- ``gaussian`` and ``no noise``: the exploration (Figure 5.2);
- ``per``: proportional prioritised replay (Figure 5.5);
- ``small critic`` and ``small actor``: a linear critic or a linear actor, the thesis' ``{}`` (Figure 5.7);
- ``positions ff``, ``positions window ff``, ``positions window gru``: the velocities hidden (the cart
  observes ``(d, theta)`` only): a feed-forward actor and critic on the current frame, both on a window of the
  last :data:`WINDOW` frames, and a recurrent (GRU) actor on that window with the critic on it (the thesis'
  recurrent actor with BPTT over 10 steps);
- ``td3``: TD3's three changes to DDPG (Fujimoto et al. 2018: clipped double Q, target policy smoothing with
  noise 0.2 clipped at 0.5, the actor and the targets updated every second critic step), everything else the
  thesis cell's: the overestimation that the thesis' future work names;
- ``thesis, bias measured``: the thesis cell again (its settings and seeds) with the critic's bias
  measured at the end (:func:`value_bias`), the DDPG side of the td3 cell's measurement;
- ``gaussian, matched spread``: independent Gaussian noise whose std is the OU process' stationary std
  sigma / sqrt(2 theta) (0.365 at Table A.2's values), where ``gaussian`` uses sigma = 0.2 itself: with
  ``gaussian`` and ``thesis`` it separates the noise's spread from its time correlation;
- ``ou in control steps``: Table A.2's OU process with its theta read per control step (``noise_dt=1``: it
  forgets over 1/theta = 6.7 steps, 0.067 s, where the thesis cell's ``noise_dt=0.01`` forgets over 6.7 s), on
  the 5 seeds of :data:`CELL_SEEDS`, each final actor's :func:`upright_fractions` measured and kept;
- ``early end costs an upright pole``: the episode's early end (the cart off its track) costs
  :data:`UPRIGHT_VALUE` = dt pi / (1 - gamma) = 3.14, what an upright pole earns for ever, instead of the thesis'
  0.1, on 5 seeds with the final actors' upright fractions;
- ``tau 5e-3``: a probe of another suspect, target networks 5 times faster, on the thesis cell's seeds 0 and 2,
  the two whose actors spin;
- ``random start angle``: the training episodes start with the pole at any angle (the environment's
  ``angle_spread = pi``), so that the replay memory holds a pole near upright and slow from the first episodes
  on, where the hanging start brings it there only once the swing-up is learned; the greedy evaluations and
  the upright fractions still start hanging. Every DDPG setting is Table A.2's; on the thesis cell's seeds
  0, 1 and 2 (0 and 2 spin there);
- ``random start, best actor``: the random start again, for :data:`LONG_STEPS` (:data:`CELL_STEPS`) on 5 seeds,
  and the run returns the actor of its best greedy evaluation (:class:`BestActor`) instead of its last one:
  standard practice (the evaluations the run already makes pick the actor), not the thesis' protocol. The
  upright fractions of the last and of the best actor so far are measured at :data:`STEPS` and at the end
  (``upright_at``), so the one cell gives the effect of keeping the best actor and of the longer budget apart;
  its first :data:`STEPS` steps on seeds 0-2 replay the ``random start angle`` runs.

:func:`balances` says which runs of a cell balance: their final actor keeps the pole within 12 degrees of
upright for at least :data:`BALANCES` (90 %) of the last 10 s of its greedy episodes, on average.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np

from course_lib.agents.ddpg import DDPG, Actor, DDPGConfig
from course_lib.checkpoints import pack_weights, read_weights, unpack_weights
from course_lib.compare import Claim, Sample, compare_findings, welch
from course_lib.metrics import mean_ci
from course_lib.results.best_actor import BestActor
from course_lib.results.grid import Grid, cache_name, curves
from course_lib.results.protocol import Experiment, one_torch_thread
from course_lib.returns import discounted_cumsum
from course_lib.training import rollout, train

ENV_ID = "course/CartPoleSwingUp-v0"
SEEDS = 3
STEPS = 120_000
LONG_STEPS = 200_000  # the budget of the probe "random start, best actor"
SELECT_STEPS = 160_000  # the budget of "random start, best of 10"
EVAL_EVERY = 10_000
EVAL_EPISODES = 2
Q_EVERY = 1000
BIAS_EPISODES = 5  # greedy episodes of value_bias at the end of a run that measures it
UPRIGHT_EPISODES = 5  # greedy episodes of upright_fractions at the end of a run that measures it
UPRIGHT_WINDOW = 1000  # the last 10 s of a 20 s episode
BALANCES = 0.9  # a run balances if its final actor keeps the pole upright this fraction of the last 10 s
WINDOW = 10  # frames in the window of the hidden-velocity cells: the thesis' BPTT limit of 10 steps
HIDDEN_VELOCITIES = dict(observe_velocities=False)
TD3 = dict(twin_critics=True, target_noise=0.2, target_noise_clip=0.5, policy_delay=2)  # Fujimoto et al.'s values
OU_STATIONARY_STD = DDPGConfig().noise_sigma / math.sqrt(2 * DDPGConfig().noise_theta)  # sigma / sqrt(2 theta)
UPRIGHT_VALUE = round(0.01 * math.pi / (1 - DDPGConfig().gamma), 4)  # dt pi / (1 - gamma): an upright pole forever
CELLS: dict[str, dict] = {
    "thesis": {},
    "sgd": dict(optimizer="sgd"),
    "gaussian": dict(noise="gaussian"),
    "no noise": dict(noise="none"),
    "per": dict(prioritized=True),
    "small critic": dict(critic_hidden=()),
    "small actor": dict(actor_hidden=()),
    "positions ff": dict(env=HIDDEN_VELOCITIES),
    "positions window ff": dict(env=HIDDEN_VELOCITIES, window=WINDOW),
    "positions window gru": dict(env=HIDDEN_VELOCITIES, window=WINDOW, actor_frames=WINDOW),
    "td3": dict(TD3, measure_bias=True),
    "thesis, bias measured": dict(measure_bias=True),
    "gaussian, matched spread": dict(noise="gaussian", noise_sigma=OU_STATIONARY_STD),
    "ou in control steps": dict(noise_dt=1.0, measure_upright=True),
    "tau 5e-3": dict(tau=5e-3),
    "early end costs an upright pole": dict(env=dict(early_end_penalty=UPRIGHT_VALUE), measure_upright=True),
    "random start angle": dict(train_env=dict(angle_spread=math.pi), measure_upright=True),
    "random start, best actor": dict(train_env=dict(angle_spread=math.pi), keep_best=True, measure_upright=True,
                                     upright_at=[STEPS, LONG_STEPS]),
    "random start, best of 10": dict(train_env=dict(angle_spread=math.pi), keep_best=True, select_episodes=10,
                                     measure_upright=True, upright_at=[STEPS, SELECT_STEPS]),
}
CELL_SEEDS: dict[str, list[int]] = {  # cells run on these seeds instead of 0..SEEDS-1
    "ou in control steps": list(range(5)),
    "tau 5e-3": [0, 2],  # a probe on the thesis cell's two spinning seeds
    "early end costs an upright pole": list(range(5)),
    "random start angle": [0, 1, 2],  # the thesis cell's seeds (0 and 2 spin there)
    "random start, best actor": [0, 1],  # a probe, stopped after two seeds (lesson 08 says why)
    "random start, best of 10": list(range(5)),
}
CELL_STEPS: dict[str, int] = {"random start, best actor": LONG_STEPS,  # cells run this many steps, not STEPS
                              "random start, best of 10": SELECT_STEPS}
KEEP_ACTORS = ("thesis", "ou in control steps", "early end costs an upright pole", "random start angle",
               "random start, best actor", "random start, best of 10")


def make_env(env: dict | None = None, window: int = 1) -> gym.Env:
    """The swing-up with the environment arguments ``env``; with ``window`` = k > 1 the observation is the
    last k observations, oldest first, flattened (gymnasium's ``FrameStackObservation``, which repeats the
    first observation of an episode to fill the window, and ``FlattenObservation``)."""
    made = gym.make(ENV_ID, **(env or {}))
    if window > 1:
        stacked = gym.wrappers.FrameStackObservation(made, window, padding_type="reset")
        made = gym.wrappers.FlattenObservation(stacked)
    return made


def value_bias(agent: DDPG, env: gym.Env, episodes: int, seed: int) -> dict:
    """How far the critic's value of the greedy policy is from the return it gets: over ``episodes`` greedy
    episodes (seeds ``seed``, ``seed + 1``, ...; :func:`course_lib.training.rollout`), the mean of
    ``Q(s_t, mu(s_t))`` (the first critic) and of the discounted return-to-go ``G_t = sum_k gamma^k r_{t+k}``
    (:func:`course_lib.returns.discounted_cumsum`), on every step of an episode that ended in a terminal state
    and on the first half of one cut by the time limit (where the cut's missing tail weighs at most
    gamma^(T/2), 4e-5 at T = 2000); ``bias`` is their difference, ``mean(Q - G)`` (> 0: overestimation)."""
    q_all, g_all = [], []
    for k in range(episodes):
        episode = rollout(agent, env, seed + k, record=("observations",))
        used = episode.length if episode.terminated else episode.length // 2
        states = np.asarray(episode.observations[:used], np.float32)
        q_all.append(agent.q_values(states, agent.act(states)))
        g_all.append(discounted_cumsum(episode.rewards, agent.config.gamma)[:used])
    q, g = np.concatenate(q_all), np.concatenate(g_all)
    return {"q": round(float(q.mean()), 4), "return": round(float(g.mean()), 4),
            "bias": round(float((q - g).mean()), 4)}


def upright_fractions(policy, env: gym.Env, episodes: int, seed: int, window: int = UPRIGHT_WINDOW) -> list[float]:
    """Per greedy episode of ``policy`` (seeds ``seed``, ``seed + 1``, ...; :func:`course_lib.training.rollout`),
    the fraction of its last ``window`` steps with ``info["upright"]`` (the pole within 12 degrees of upright);
    the steps an episode that ended early did not play count as not upright."""
    fractions = []
    for k in range(episodes):
        flags = [info["upright"] for info in rollout(policy, env, seed + k, record=("infos",)).infos]
        fractions.append(round(sum(flags[-window:]) / window, 4))
    return fractions


def run_one(
    cell: dict,
    seed: int,
    steps: int,
    eval_every: int = EVAL_EVERY,
    eval_episodes: int = EVAL_EPISODES,
    keep_actor: bool = False,
) -> dict:
    """One DDPG run of a cell (its DDPGConfig fields, plus ``env`` and ``window`` for :func:`make_env`,
    ``train_env``, environment arguments of the training environment only, on top of ``env`` (the greedy
    evaluations keep ``env``'s), ``measure_bias`` for :func:`value_bias` of the final agent on
    :data:`BIAS_EPISODES` episodes, as ``value_bias``, ``measure_upright`` for the final actor's
    :func:`upright_fractions`, ``keep_best`` to end the run with the actor of its best greedy evaluation
    (:class:`BestActor`; ``best_step`` and ``best_return`` say which) in place of the last one,
    ``select_episodes`` = n to pick that actor on n greedy episodes of its own (``select_returns``), and
    ``upright_at``, evaluation steps at which the upright fractions of the current and of the best actor so
    far are measured, as ``upright_at``); with ``keep_actor``, the final actor's state dict
    (:func:`~course_lib.checkpoints.pack_weights`) as ``actor_state``."""
    config = dict(cell)
    env_kwargs, window = config.pop("env", None), config.pop("window", 1)
    train_kwargs = {**(env_kwargs or {}), **config.pop("train_env", {})}
    measure_bias = config.pop("measure_bias", False)
    measure_upright = config.pop("measure_upright", False)
    keep_best, upright_at = config.pop("keep_best", False), tuple(config.pop("upright_at", ()))
    select_episodes = config.pop("select_episodes", 0)
    with one_torch_thread():
        env = make_env(train_kwargs, window)
        agent = DDPG(env.observation_space.shape[0], env.action_space.low, env.action_space.high, seed=seed,
                     **config)
        evaluation = gym.vector.SyncVectorEnv([lambda: make_env(env_kwargs, window)] * eval_episodes)

        def upright(policy) -> list[float]:
            return upright_fractions(policy, make_env(env_kwargs, window), UPRIGHT_EPISODES, 7000 + seed)

        selection = gym.vector.SyncVectorEnv([lambda: make_env(env_kwargs, window)] * select_episodes) \
            if select_episodes else None
        tracker = BestActor(agent, evaluation, eval_episodes, upright, upright_at, selection)
        history = train(agent, env, steps, seed=seed, eval_every=eval_every, on_eval=tracker)
        kept = {"upright_at": tracker.measured} if upright_at else {}
        if keep_best:
            agent.actor.load_state_dict(tracker.best_state)
            kept.update(best_step=tracker.best_step, best_return=round(tracker.best_return, 4))
        if select_episodes:
            kept["select_returns"] = [round(r, 4) for r in tracker.select_returns]
        if measure_bias:
            kept["value_bias"] = value_bias(agent, make_env(env_kwargs, window), BIAS_EPISODES, 5000 + seed)
        if measure_upright:
            kept["upright"] = upright(agent)
    if keep_actor:
        kept["actor_state"] = pack_weights(agent.actor)
    q = history.metrics.get("q_mean", np.zeros(0))
    blocks = len(q) // Q_EVERY
    return {
        "episode_returns": [round(r, 4) for r in history.episode_returns.tolist()],
        "episode_lengths": history.episode_lengths.tolist(),
        "episode_end_steps": history.episode_end_steps.tolist(),
        "eval_steps": tracker.steps,
        "eval_returns": [round(r, 4) for r in tracker.returns],
        "q_steps": history.update_steps[Q_EVERY - 1 : blocks * Q_EVERY : Q_EVERY].tolist(),
        "q_mean": [round(v, 4) for v in q[: blocks * Q_EVERY].reshape(blocks, Q_EVERY).mean(axis=1).tolist()],
        **kept,
    }


def grids(cells: dict[str, dict], seeds: list[int], steps: int, eval_every: int = EVAL_EVERY,
          eval_episodes: int = EVAL_EPISODES, cell_seeds: dict[str, list[int]] | None = None,
          cell_steps: dict[str, int] | None = None) -> list[Grid]:
    """One grid per list of seeds: the cells on ``seeds``, then each list of ``cell_seeds`` with its cells, in the
    order of ``cells``; run ``"NAME seed=S"`` is :func:`run_one` of cell NAME for ``steps`` steps (those of
    ``cell_steps`` for its cells), keeping the actor of the cells in :data:`KEEP_ACTORS`."""
    groups: dict[tuple[int, ...], dict[str, dict]] = {}
    for name, cell in cells.items():
        groups.setdefault(tuple((cell_seeds or {}).get(name, seeds)), {})[name] = cell
    return [Grid(run_one, group, list(group_seeds),
                 lambda name, cell, seed: dict(cell=cell, seed=seed, steps=(cell_steps or {}).get(name, steps),
                                               eval_every=eval_every,
                                               eval_episodes=eval_episodes, keep_actor=name in KEEP_ACTORS))
            for group_seeds, group in groups.items()]


def swingup_files(*parts: dict[str, list[dict]], cells: dict[str, dict], seeds: list[int], steps: int,
                  eval_every: int = EVAL_EVERY, eval_episodes: int = EVAL_EPISODES,
                  cell_seeds: dict[str, list[int]] | None = None, cell_steps: dict[str, int] | None = None) -> dict:
    """``swingup.json`` and the kept actors (:func:`actor_file`'s names) from each of :func:`grids`' finished
    cells (``parts``): the settings, the finished cells with their runs (``cell_seeds``: those run on their own
    seeds, ``cell_steps``: those run for their own number of steps), and ``missing``, the cells still to
    come."""
    finished = {name: runs for part in parts for name, runs in part.items()}
    own = {name: list(cell_seeds[name]) for name in cells if name in (cell_seeds or {})}
    runs = {name: [dict(run) for run in finished[name]] for name in cells if name in finished}
    actors = {}
    for name, seed_runs in runs.items():
        for seed, run in zip(own.get(name, seeds), seed_runs):
            if "actor_state" in run:
                actors[actor_file(seed, name).name] = unpack_weights(run.pop("actor_state"))
    results = {
        "env_id": ENV_ID,
        "steps": steps,
        "seeds": list(seeds),
        "cell_seeds": {name: seeds_of_cell for name, seeds_of_cell in own.items() if name in runs},
        "cell_steps": {name: n for name, n in (cell_steps or {}).items() if name in runs},
        "eval_every": eval_every,
        "eval_episodes": eval_episodes,
        "cells": {name: cells[name] for name in runs},
        "runs": runs,
        "missing": [name for name in cells if name not in runs],
    }
    return {**actors, "swingup.json": results}


def run_grid(
    cells: dict[str, dict],
    seeds: list[int],
    steps: int,
    cache_dir: str | Path | None = None,
    eval_every: int = EVAL_EVERY,
    eval_episodes: int = EVAL_EPISODES,
    actor_dir: str | Path | None = None,
    finished_only: bool = False,
    cell_seeds: dict[str, list[int]] | None = None,
    cell_steps: dict[str, int] | None = None,
    **options,
) -> dict:
    """Every cell for its seeds (:func:`grids`, cached in ``cache_dir`` if given; ``options`` go to
    :func:`course_lib.results.grid.run_grid`); returns the results file's contents (:func:`swingup_files`).
    With ``actor_dir``, the kept actors are saved there (:func:`actor_file`). With ``finished_only``, nothing
    runs: the file holds the cells whose every seed is already in the cache."""
    sizes = dict(cells=cells, seeds=seeds, steps=steps, eval_every=eval_every, eval_episodes=eval_episodes,
                 cell_seeds=cell_seeds, cell_steps=cell_steps)
    files = swingup_files(*(g.run(cache_dir, finished_only=finished_only, **options) for g in grids(**sizes)),
                          **sizes)
    results = files.pop("swingup.json")
    for filename, state in files.items():
        if actor_dir is not None:
            (Path(actor_dir) / filename).write_bytes(state)
    return results


def settings() -> dict:
    """The grid's settings from this module's constants, read when called."""
    return dict(cells=CELLS, seeds=list(range(SEEDS)), steps=STEPS, eval_every=EVAL_EVERY,
                eval_episodes=EVAL_EPISODES, cell_seeds=CELL_SEEDS, cell_steps=CELL_STEPS)


def seeds_of(results: dict, name: str) -> list[int]:
    """The seeds cell ``name`` of a results file ran on."""
    return results.get("cell_seeds", {}).get(name, results["seeds"])


REPORT = f"""\
Every cell is DDPGConfig's defaults (the thesis' Table A.2: actor 50-50, critic 100-100, Adam, OU noise with
theta 0.15 and sigma 0.2, uniform replay, critic and actor learning from 1e4 and 3e4 steps) with the changes
listed below (the module's docstring says what each tests), for {SEEDS} seeds of {STEPS} steps unless the list
names its seeds (and """ + "; ".join(f"{n} steps for {name}" for name, n in CELL_STEPS.items()) + f""").
Every run records a greedy evaluation of {EVAL_EPISODES} episodes every {EVAL_EVERY} steps and the critic's
mean predicted value over every {Q_EVERY} updates; a cell that measures them, the critic's bias over
{BIAS_EPISODES} greedy episodes and the upright fractions of {UPRIGHT_EPISODES} greedy episodes.

""" + "\n".join(f"- {name}: {cell or 'the thesis settings'}"
                + (f" (seeds {', '.join(map(str, CELL_SEEDS[name]))})" if name in CELL_SEEDS else "")
                for name, cell in CELLS.items()) + """

The tau 5e-3 runs were made by a probe script calling `run_one` with the grid's own params; their results and the
script's timing were stored in the cache as the grid stores a run. The random start angle, random start, best actor
and random start, best of 10 runs were made one cell at a time by the grid itself (`grids` of that cell alone,
`Grid.run` into the committed cache, one seed per process), with the params `make` gives them."""

EXPERIMENT = Experiment(
    "ddpg_swingup",
    grids=lambda: grids(**settings()),
    summarize=lambda *parts: swingup_files(*parts, **settings()),
    records=lambda: {
        "seeds": f"0..{SEEDS - 1}" + "".join(f"; {name}: {', '.join(map(str, seeds))}"
                                              for name, seeds in CELL_SEEDS.items()),
        "steps per run": f"{STEPS}" + "".join(f"; {name}: {n}" for name, n in CELL_STEPS.items()),
        "environment": ENV_ID,
        "torch": "1 thread",
    },
    report=REPORT,
)


def per_seed(results: dict, name: str, measure: str, last: int = 3) -> np.ndarray:
    """One value per seed of cell ``name``: ``final``, the mean of its last ``last`` greedy evaluations;
    ``area``, the mean of all of them (a measure of speed); ``q_max``, the largest mean ``Q(s, a)`` its critic
    predicted; ``bias``, the critic's :func:`value_bias` at the end; ``upright``, the mean of the final actor's
    :func:`upright_fractions` (these two for the cells that measure them)."""
    runs = results["runs"][name]
    if measure == "q_max":
        return np.array([max(run["q_mean"], default=np.nan) for run in runs])
    if measure == "bias":
        return np.array([run["value_bias"]["bias"] for run in runs])
    if measure == "upright":
        return np.array([np.mean(run["upright"]) for run in runs])
    returns = curves(results, name)[1]
    if measure == "final":
        return returns[:, -last:].mean(axis=1)
    if measure == "area":
        return returns.mean(axis=1)
    raise ValueError(f"measure is one of final, area, q_max, bias, upright; got {measure!r}")


def balances(results: dict, name: str) -> np.ndarray:
    """Per seed of cell ``name`` (one that measures ``upright``), whether its final actor balances: the pole
    within 12 degrees of upright for at least :data:`BALANCES` of the last 10 s, on average over its
    :data:`UPRIGHT_EPISODES` greedy episodes."""
    return per_seed(results, name, "upright") >= BALANCES


def summary(results: dict, last: int = 3) -> list[dict]:
    """Per cell, the mean over seeds and the 95% CI half-width of :func:`per_seed`'s ``final``, ``area`` and
    ``q_max``."""
    rows = []
    for name, runs in results["runs"].items():
        row = {"name": name, "seeds": len(runs)}
        for measure in ("final", "area", "q_max"):
            mean, half = mean_ci(per_seed(results, name, measure, last))
            row[measure], row[f"{measure}_ci"] = float(mean), float(half)
        rows.append(row)
    return rows


FINDINGS = [  # finding, what the source says, the cell, its claimed direction against the reference, measure, reference
    ("SGD does not converge", "Fig. 5.1: unable to converge", "sgd", "lower", "final", "thesis"),
    ("without noise, no good solution", "Fig. 5.2: little chance", "no noise", "lower", "final", "thesis"),
    ("proportional PER learns faster", "Fig. 5.5: better, faster", "per", "higher", "area", "thesis"),
    ("... and better", "Fig. 5.5: better, faster", "per", "higher", "final", "thesis"),
    ("a too-small critic fails", "Fig. 5.7: unable to converge", "small critic", "lower", "final", "thesis"),
    ("... and its output grows", "slowly diverged", "small critic", "higher", "q_max", "thesis"),
    ("a small actor learns, a small critic not", "Fig. 5.7", "small actor", "higher", "final", "small critic"),
    ("double Q lowers the overestimation", "future work (6.1)", "td3", "lower", "bias", "thesis, bias measured"),
    ("TD3 learns better than DDPG", "Fujimoto et al. 2018", "td3", "higher", "final", "thesis"),
]
"""The findings :func:`findings` judges: the thesis' (sections 5.2-5.5, 6.1) and TD3's paper's."""


def findings(results: dict, last: int = 3) -> list[dict]:
    """Every finding of :data:`FINDINGS` whose two cells have finished, judged by the course's comparison rule
    (:func:`course_lib.compare.compare_findings`: Welch's test on :func:`per_seed` values, Holm over the
    finished rows), with ``"cell"``, ``"measure"``, ``"reference"`` and ``"p_alone"``, Welch's p-value before the
    correction; a finding whose cells have not finished has ``verdict`` and ``p_alone`` None."""
    done = [row for row in FINDINGS if row[2] in results["runs"] and row[5] in results["runs"]]
    judged = compare_findings([
        (finding, source, (Claim(direction), per_seed(results, cell, measure, last),
                           per_seed(results, reference, measure, last)))
        for finding, source, cell, direction, measure, reference in done
    ])
    verdicts = {row: j["verdict"] for row, j in zip(done, judged)}

    def alone(cell: str, measure: str, reference: str) -> float:
        return welch(Sample.of(per_seed(results, cell, measure, last)),
                     Sample.of(per_seed(results, reference, measure, last)))[1]

    return [{"finding": row[0], "thesis": row[1], "cell": row[2], "measure": row[4], "reference": row[5],
             "verdict": verdicts.get(row), "p_alone": alone(row[2], row[4], row[5]) if row in verdicts else None}
            for row in FINDINGS]


def results_file() -> Path:
    return EXPERIMENT.file("swingup.json")


def load(path: Path | None = None) -> dict:
    return EXPERIMENT.load("swingup.json", path)


def actor_file(seed: int, cell: str = "thesis", folder: str | Path | None = None) -> Path:
    """Where the final actor of ``cell`` (one of :data:`KEEP_ACTORS`) for ``seed`` is kept:
    ``actor_seed<S>.pt`` for the thesis cell, ``actor_<cell>_seed<S>.pt`` for the others."""
    tag = "" if cell == "thesis" else f"{cache_name(cell)}_"
    return Path(folder or EXPERIMENT.folder) / f"actor_{tag}seed{seed}.pt"


def load_actor(seed: int, folder: Path | None = None, cell: str = "thesis") -> Actor:
    """The shipped final actor of ``cell`` (default the thesis cell) for ``seed`` (a plain :class:`Actor`;
    ``act`` it with ``actor(torch.as_tensor(obs))``)."""
    actor = Actor(4, [-1.0], [1.0], DDPGConfig(**{k: v for k, v in CELLS[cell].items()
                                                  if k in ("actor_hidden",)}).actor_hidden)
    actor.load_state_dict(read_weights(actor_file(seed, cell, folder)))
    return actor.eval()


__all__ = [
    "BALANCES",
    "CELL_SEEDS",
    "CELL_STEPS",
    "LONG_STEPS",
    "SELECT_STEPS",
    "BestActor",
    "actor_file",
    "balances",
    "seeds_of",
    "upright_fractions",
    "CELLS",
    "ENV_ID",
    "EXPERIMENT",
    "FINDINGS",
    "OU_STATIONARY_STD",
    "REPORT",
    "SEEDS",
    "STEPS",
    "TD3",
    "WINDOW",
    "curves",
    "findings",
    "grids",
    "load",
    "load_actor",
    "make_env",
    "per_seed",
    "results_file",
    "run_grid",
    "run_one",
    "settings",
    "summary",
    "swingup_files",
    "value_bias",
]
