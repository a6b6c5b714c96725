"""Short probes towards a learned torque balance on ``course/HumanoidBalance-v0`` (issue 31, item 1): one seed,
one change at a time against a named earlier probe, each a :func:`course_lib.results.ddpg_balance.run_one` run
whose greedy actor plays :data:`EVAL_EPISODES` episodes every :data:`EVAL_EVERY` steps.

``python -m course_lib.results make ddpg_balance_probes --local`` runs every probe of :data:`PROBES` not yet in
the cache (one after the other) and writes ``probes.json`` (:func:`probe_table`); :data:`REPORT` is its README's
lab report. A probe is a measurement on the way, not a result: a change that stands on seed 0 still needs the
3-seed grid of ``ddpg_balance``.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym

from course_lib.results.ddpg_balance import ENV_ID, run_one
from course_lib.results.ddpg_swingup import TD3
from course_lib.results.grid import Grid
from course_lib.results.protocol import Experiment

SEED = 0
EVAL_EVERY = 20_000
EVAL_EPISODES = 3

# The probes' common ground: the earlier session's probe settings (issue 31) at the task's own control step of
# 0.01 s: torques of 0.2 of the force limits, observations standardised over 10 000 exploration steps, Gaussian
# exploration noise of std 0.1 (2 % of the limits); Table A.2 for everything else.
BASE: dict = {"env": {"torque_scale": 0.2}, "normalize": 10_000, "noise": "gaussian", "noise_sigma": 0.1}


# the standing controller's play put in the replay memory before learning (Vecerik et al. 2017's demonstrations)
DEMOS = {"steps": 20_000, "n": 50, "sigma": 0.05}
LEAD_IN = {"steps": 500, "sigma": 0.05}  # training starts up to 5 s into the controller's standing

# name -> what changed, against which probe, the run's config and steps
PROBES: dict[str, dict] = {
    "base": {"against": None, "change": "the common ground (BASE)", "config": BASE, "steps": 60_000},
    "reward x100": {"against": "base", "change": "the agent learns from 100 r (1/dt: about 1 per step standing, "
                    "-10 at a fall)", "config": {**BASE, "reward_scale": 100.0}, "steps": 60_000},
    "TD3": {"against": "base", "change": "TD3's clipped double Q, target smoothing 0.2 (clip 0.5), delay 2",
            "config": {**BASE, **TD3}, "steps": 60_000},
    "gamma 0.995": {"against": "base", "change": "gamma 0.995 (a horizon of 2 s instead of 1 s)",
                    "config": {**BASE, "gamma": 0.995}, "steps": 60_000},
    "PD demonstrations": {"against": "base", "change": "the replay memory starts with 20 000 steps of the "
                          "standing PD controller plus Gaussian noise 0.05, stored as 50-step transitions "
                          "(ddpg_balance.add_demonstrations)", "config": {**BASE, "demonstrations": DEMOS},
                          "steps": 60_000},
    "TD3, demonstrations": {"against": "PD demonstrations", "change": "TD3's three changes with the "
                            "demonstrations (its clipped double Q against the critic's extrapolation beyond them)",
                            "config": {**BASE, **TD3, "demonstrations": DEMOS}, "steps": 60_000},
    "lead-in": {"against": "base", "change": "training episodes start after 0-500 steps of the standing PD "
                "controller plus Gaussian noise 0.05 (ddpg_balance.LeadIn: the start states of standing)",
                "config": {**BASE, "lead_in": LEAD_IN}, "steps": 60_000},
}


def probe_grid() -> Grid:
    """Run ``"NAME seed=0"`` is :func:`run_one` of probe NAME's config and steps."""
    return Grid(run_one, PROBES, [SEED],
                lambda name, probe, seed: dict(seed=seed, steps=probe["steps"], config=probe["config"],
                                               eval_every=EVAL_EVERY, eval_episodes=EVAL_EPISODES))


def control_step(config: dict) -> float:
    """The control step (s) of a probe's environment arguments."""
    return gym.make(ENV_ID, **config.get("env", {})).unwrapped.dt


def horizon_steps(config: dict) -> int:
    return gym.make(ENV_ID, **config.get("env", {})).unwrapped.horizon


def probe_table(cells: dict[str, list[dict]]) -> dict:
    """``probes.json``: per finished probe, what changed against which, its greedy episodes' standing time (s)
    at every evaluation, whether every episode of the last stood the whole episode, its training CPU time, its
    episode count and the critic's diagnostics (``ddpg_balance.greedy_diagnostics`` and
    ``standing_pd_diagnostics``)."""
    rows = {}
    for name, (run,) in cells.items():
        probe = PROBES[name]
        dt, horizon = control_step(probe["config"]), horizon_steps(probe["config"])
        rows[name] = {
            "against": probe["against"], "change": probe["change"], "config": probe["config"],
            "steps": probe["steps"], "eval_steps": run["eval_steps"],
            "stood_s": [[round(n * dt, 3) for n in row] for row in run["eval_lengths"]],
            "stands": all(n == horizon for n in run["eval_lengths"][-1]),
            "train_cpu_s": run["train_cpu_s"], "episodes": len(run["episode_lengths"]),
            **{key: run[key] for key in run if key.startswith(("check_", "pd_"))},
        }
    return {"env_id": ENV_ID, "seed": SEED, "eval_every": EVAL_EVERY, "eval_episodes": EVAL_EPISODES,
            "probes": rows}


def screen(table: dict) -> dict[str, dict]:
    """The probes' screening rule, applied to ``probes.json``'s rows: a change is *longer* when the mean standing
    time of its last evaluation exceeds that of the probe it changes (``against``), else *not longer*; one seed
    and three episodes make it a screen for the 3-seed grid, not a test. Per probe: its last and best
    evaluation's mean (s), its reference's last mean, and the word."""
    rows = table["probes"]
    out = {}
    for name, row in rows.items():
        means = [sum(stood) / len(stood) for stood in row["stood_s"]]
        against = rows.get(row["against"]) if row["against"] else None
        reference = None if against is None else sum(against["stood_s"][-1]) / len(against["stood_s"][-1])
        out[name] = {"last": round(means[-1], 3), "best": round(max(means), 3), "reference": reference,
                     "screen": None if reference is None else ("longer" if means[-1] > reference else "not longer")}
    return out


REPORT = f"""\
Probes of one seed ({SEED}), each one change against an earlier probe (`probes.json`: `against`, `change`), run
one at a time at the lowest priority on a machine shared with other runs, so only their CPU times mean anything.
Every {EVAL_EVERY} steps the greedy actor plays {EVAL_EPISODES} episodes (`course_lib.training.train`'s evaluations,
as in `ddpg_balance`); `stood_s` is how long each stood; the critic's diagnostics (`check_*`, `pd_*`) are taken
at the end, from the start of `ddpg_balance`'s check episode (seed 20 000). The target of issue 31 is the whole episode (10 s) on 2 of 3
seeds; the StandingPD controller stands it, zero torque falls in 0.175 s. A probe of 60 000 steps cost
190-280 s of CPU here (several runs shared the 2 cores), the lead-in about 1 000 s (its controller's steps
before every training episode). Planned and not run, for lack of CPU once the kept cell worked (issue 31's
session of 24 Dec, 19:37-22:37 UTC): no critic L2, wider training starts, noise 0.05, torques at the physics
rate, faster targets, a 0.005 s control step, the lead-in with demonstrations and 1-step demonstrations."""

EXPERIMENT = Experiment(
    "ddpg_balance_probes",
    grids=lambda: [probe_grid()],
    summarize=lambda cells: {"probes.json": probe_table(cells)},
    records=lambda: {"seed": SEED, "probes": len(PROBES), "environment": ENV_ID, "torch": "1 thread"},
    report=REPORT,
)


def load(path: Path | None = None) -> dict:
    return EXPERIMENT.load("probes.json", path)


__all__ = ["BASE", "DEMOS", "EXPERIMENT", "LEAD_IN", "PROBES", "REPORT", "SEED", "load", "probe_grid", "probe_table",
           "screen"]
