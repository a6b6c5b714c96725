"""Lesson 08's "beyond the cart": DDPG learning to keep the humanoid standing under joint torque control,
``course/HumanoidBalance-v0``, the thesis' bipedal balancing task (Silvestr Stanko, bachelor's thesis "Neural
networks for humanoid robot control", CTU Prague 2016, section 5.5.2: "The robot was able to successfully
balance after ~ 600 k episodes", Table A.2 for the settings, whose "Training epochs > 1e6" leaves the unit open
too).

``python -m course_lib.results make ddpg_balance --local`` runs :data:`EXPERIMENT`: one DDPG run
(:func:`run_one`, seed :data:`SEED`, DDPGConfig's defaults, which are the thesis' Table A.2) of :data:`STEPS`
steps, and writes ``balance.json`` (:func:`balance_files`: the run's greedy evaluations, block means of its
training episodes and critic diagnostics, and the episodes of the :data:`BASELINES`) and the final actor
``actor_seed<S>.pt`` (:func:`load_actor`); :data:`REPORT` is its README's lab report.
"""

from __future__ import annotations

import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from course_lib.agents.ddpg import DDPG, Actor, DDPGConfig
from course_lib.checkpoints import pack_weights, read_weights, unpack_weights
from course_lib.envs.humanoid.balance import StandingPD
from course_lib.noise import OrnsteinUhlenbeckNoise
from course_lib.results.best_actor import BestActor
from course_lib.results.grid import Grid
from course_lib.results.protocol import Experiment, one_torch_thread
from course_lib.returns import discounted_cumsum
from course_lib.training import rollout, train

ENV_ID = "course/HumanoidBalance-v0"
SEED = 0
STEPS = 300_000
EVAL_EVERY = 20_000
EVAL_EPISODES = 5
METRIC_BLOCK = 5000  # steps per block mean of the critic's loss and predicted value
BASELINE_EPISODES = 10
CHECK_SEED = 20_000  # the greedy episode a test replays on the shipped actor
CONFIG: dict = {}  # the thesis' settings are DDPGConfig's defaults
MIN_STD = 1e-3  # the smallest std observation_scale divides by (an entry that hardly varies is not blown up)

# The cell of the changes that the probes kept (course_lib.results.ddpg_balance_probes, each one change against an
# earlier probe): torques of 0.2 of the force limits, observations standardised over 10 000 exploration steps,
# Gaussian exploration noise of std 0.1, TD3's three changes, and the replay memory started with 20 000 steps of the
# standing PD controller (plus noise 0.05) stored as 50-step transitions; Table A.2 for the rest.
KEPT = "TD3 demonstrations"
KEPT_CONFIG: dict = {"env": {"torque_scale": 0.2}, "normalize": 10_000, "noise": "gaussian", "noise_sigma": 0.1,
                     "twin_critics": True, "target_noise": 0.2, "target_noise_clip": 0.5, "policy_delay": 2,
                     "demonstrations": {"steps": 20_000, "n": 50, "sigma": 0.05}}
KEPT_SEEDS = (0, 1, 2)
KEPT_STEPS = 300_000
# the same cell ending with the actor of its best evaluation, picked on 10 greedy episodes of its own (as lesson
# 08's swing-up fix does: standard practice, not the thesis' protocol)
KEPT_BEST = "TD3 demonstrations, best of 10"
KEPT_BEST_CONFIG: dict = {**KEPT_CONFIG, "select_episodes": 10}
STAND_EPISODES = 20  # greedy episodes of each final actor, from seeds STAND_SEED, STAND_SEED + 1, ...
STAND_SEED = 30_000


class ZeroTorque:
    """The do-nothing baseline: every motor off."""

    batched = True

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        return np.zeros((*np.shape(obs)[:-1], 12), np.float32)


def play(policy, seed: int, env: gym.Env | None = None) -> tuple[int, float]:
    """Length (steps) and return of one greedy episode of ``policy`` from ``reset(seed=seed)``
    (:func:`course_lib.training.rollout`) on ``env`` (default the task itself), which it closes."""
    env = env or gym.make(ENV_ID)
    episode = rollout(policy, env, seed)
    env.close()
    return episode.length, round(episode.total, 4)


class WithExplorationNoise:
    """``policy``'s action plus the exploration noise of the run (Table A.2's Ornstein-Uhlenbeck process,
    started at 0), clipped to [-1, 1]: what the agent's exploration does to a controller that can stand."""

    batched = True

    def __init__(self, policy, seed: int):
        cfg = DDPGConfig(**CONFIG)
        self.policy = policy
        self.noise = OrnsteinUhlenbeckNoise(12, 1, cfg.noise_theta, cfg.noise_sigma, dt=cfg.noise_dt,
                                            method=cfg.noise_method, seed=seed)

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        return np.clip(self.policy.act(obs) + self.noise.sample()[0], -1.0, 1.0).astype(np.float32)


BASELINES = {
    "zero_torque": lambda seed: ZeroTorque(),
    "standing_pd": lambda seed: StandingPD(),
    "standing_pd_with_noise": lambda seed: WithExplorationNoise(StandingPD(), seed),
}


def baselines(episodes: int = BASELINE_EPISODES) -> dict:
    """Episode lengths and returns of each of :data:`BASELINES` (zero torque, the standing PD controller, and
    that controller with the run's exploration noise added), from seeds 0..episodes-1."""
    out = {}
    for name, policy_for in BASELINES.items():
        played = [play(policy_for(seed), seed) for seed in range(episodes)]
        out[name] = {"lengths": [p[0] for p in played], "returns": [p[1] for p in played]}
    return out


def block_means(steps: np.ndarray, values: np.ndarray, block: int) -> tuple[list[int], list[float]]:
    """Means of ``values`` over blocks of ``block`` environment steps (the block's end step, its mean)."""
    ends = (steps - 1) // block
    keys = np.unique(ends)
    return [int((k + 1) * block) for k in keys], [round(float(values[ends == k].mean()), 5) for k in keys]


def make_env(env: dict | None = None, scale: tuple[np.ndarray, np.ndarray] | None = None) -> gym.Env:
    """The balance task with the environment arguments ``env`` (``dt``, ``substeps``, ...); with ``scale`` =
    (mean, std) its observations are standardised, ``(o - mean) / std``."""
    made = gym.make(ENV_ID, **(env or {}))
    if scale is None:
        return made
    mean, std = (np.asarray(x, np.float32) for x in scale)
    space = gym.spaces.Box(-np.inf, np.inf, made.observation_space.shape, np.float32)
    return gym.wrappers.TransformObservation(made, lambda o: ((o - mean) / std).astype(np.float32), space)


def observation_scale(env: dict | None, config: dict, steps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std (at least :data:`MIN_STD`) of each observation entry over ``steps`` steps of the play that
    precedes learning: a fresh agent of ``config`` (its near-zero actor plus its exploration noise; seed
    ``seed``) on the task with ``env``'s arguments, episode after episode."""
    made = make_env(env)
    explorer = DDPG(made.observation_space.shape[0], made.action_space.low, made.action_space.high, seed=seed,
                    **config)
    seen, (obs, _) = [], made.reset(seed=seed)
    for _ in range(steps):
        seen.append(obs)
        obs, _, terminated, truncated, _ = made.step(explorer.act(obs, explore=True))
        if terminated or truncated:
            obs, _ = made.reset()
    made.close()
    seen = np.asarray(seen, np.float64)
    return seen.mean(axis=0), np.maximum(seen.std(axis=0), MIN_STD)


class Demonstrator:
    """The demonstrations' policy: :class:`StandingPD` in the units of a task of ``torque_scale``, plus
    Gaussian noise of std ``sigma`` (action units) drawn every step, clipped to [-1, 1]. It reads ``env``'s raw
    observation (``env.unwrapped.obs``), so that it plays the same on a task whose observations are
    standardised for the agent."""

    def __init__(self, env: gym.Env, torque_scale: float, sigma: float, seed: int):
        self.env, self.pd, self.sigma = env, StandingPD(torque_scale=torque_scale), float(sigma)
        self.rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        action = self.pd.act(self.env.unwrapped.obs) + self.rng.normal(0.0, self.sigma, 12)
        return np.clip(action, -1.0, 1.0).astype(np.float32)


class LeadIn(gym.Wrapper):
    """Training episodes that start where the standing controller has led the robot: after each reset a
    :class:`Demonstrator` (noise std ``sigma``) plays k ~ U{0, ..., ``steps``} steps, and the episode the agent
    sees starts there (its steps count towards the task's horizon; a lead-in that falls is played again from a
    new reset). Reference state initialisation (Peng et al. 2018's DeepMimic) with a controller for the
    reference: the agent meets the states of standing from its first episode."""

    def __init__(self, env: gym.Env, torque_scale: float, steps: int, sigma: float, seed: int):
        super().__init__(env)
        if steps < 0:
            raise ValueError(f"steps must be >= 0, got {steps}")
        self.steps, self.demonstrator = int(steps), Demonstrator(env, torque_scale, sigma, seed)
        self.lead_rng = np.random.default_rng(seed)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        k, done = int(self.lead_rng.integers(0, self.steps + 1)), 0
        while done < k:
            obs, _, terminated, truncated, info = self.env.step(self.demonstrator.act(obs))
            done += 1
            if terminated or truncated:
                obs, info = self.env.reset()
                done = 0
        return obs, info


def n_step_transitions(episode, n: int, gamma: float) -> dict[str, np.ndarray]:
    """The n-step transitions of a recorded episode (:func:`course_lib.training.rollout` with observations and
    actions): from every step t, :math:`(s_t, a_t, \sum_{k<m} \gamma^k r_{t+k+1}, s_{t+m}, m)` with
    :math:`m = \min(n, T - t)`, terminated or truncated where ``t + m = T`` and the episode was. Stored with
    ``elapsed`` = m, the critic's target bootstraps by :math:`\gamma^m` (the replay's SMDP discount), so a
    demonstration's value reaches n steps ahead whatever the agent's own actor would do there."""
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    T = episode.length
    t = np.arange(T)
    m = np.minimum(n, T - t)
    discount = gamma ** np.arange(T, dtype=np.float64)
    tails = np.concatenate([[0.0], np.cumsum(episode.rewards * discount)])
    ends = t + m == T
    return {"obs": np.asarray(episode.observations[t], np.float32),
            "action": np.asarray(episode.actions, np.float32),
            "reward": (tails[t + m] - tails[t]) / discount,
            "next_obs": np.asarray(episode.observations[t + m], np.float32),
            "terminated": ends & episode.terminated, "truncated": ends & episode.truncated,
            "elapsed": m.astype(np.float32)}


def add_demonstrations(agent: DDPG, env: gym.Env, torque_scale: float, steps: int, n: int, sigma: float,
                       seed: int) -> dict:
    """Fill ``agent``'s replay memory with about ``steps`` steps of :class:`Demonstrator` episodes on ``env`` (the
    agent's training task: its observations and reward units), each stored as :func:`n_step_transitions`; they
    stay there (the memory is larger than any run) and do not count as the agent's steps. Returns their step
    count, episode lengths and CPU seconds."""
    start, lengths = time.process_time(), []
    demonstrator = Demonstrator(env, torque_scale, sigma, seed)
    while sum(lengths) < steps:
        episode = rollout(demonstrator, env, seed + len(lengths), record=("observations", "actions"))
        found = n_step_transitions(episode, n, agent.config.gamma)
        agent.buffer.add(found["obs"], found["action"], found["reward"], found["next_obs"], found["terminated"],
                         found["truncated"], found["elapsed"])
        lengths.append(episode.length)
    return {"demo_steps": sum(lengths), "demo_lengths": lengths, "demo_cpu_s": round(time.process_time() - start, 1)}


def greedy_diagnostics(agent: DDPG, env: gym.Env, seed: int, reward_scale: float = 1.0) -> dict:
    """What the critic thinks of one greedy episode of ``agent`` on ``env`` (from ``reset(seed=seed)``), in the
    task's own reward units (the critic's values divided by ``reward_scale``): ``check_q0``, its value
    ``Q(s_0, mu(s_0))`` of the start state, against ``check_g0``, the discounted return the episode then got;
    ``check_q`` and ``check_g``, the same means over the episode's steps (the first half of one cut by the time
    limit); and ``check_saturated``, the fraction of the episode's action entries at the bounds (|a| > 0.99)."""
    episode = rollout(agent, env, seed, record=("observations",))
    used = episode.length if episode.terminated else max(1, episode.length // 2)
    states = np.asarray(episode.observations[:used], np.float32)
    actions = agent.act(states)
    q = agent.q_values(states, actions) / reward_scale
    g = discounted_cumsum(episode.rewards, agent.config.gamma)[:used]
    return {"check_q0": round(float(q[0]), 4), "check_g0": round(float(g[0]), 4),
            "check_q": round(float(q.mean()), 4), "check_g": round(float(g.mean()), 4),
            "check_saturated": round(float((np.abs(actions) > 0.99).mean()), 4)}


def standing_pd_diagnostics(agent: DDPG, env_kwargs: dict | None, scale: tuple[np.ndarray, np.ndarray] | None,
                            seed: int, reward_scale: float = 1.0) -> dict:
    """Does the critic know what standing is worth? Over the states of one episode of the standing PD controller
    (:class:`StandingPD` of the task's ``torque_scale``: the same torques in the task's action units) on the task with
    ``env_kwargs`` from ``reset(seed=seed)`` (the first half, since it stands to the time limit), the means of
    the critic's ``Q(s, a_PD)`` (``pd_q``) and of ``Q(s, mu(s))`` (``pd_q_actor``), against ``pd_g``, the
    discounted return the PD controller gets from those states (every value in the task's units; ``scale``
    standardises the states as the agent sees them)."""
    pd = StandingPD(torque_scale=(env_kwargs or {}).get("torque_scale", 1.0))
    env = make_env(env_kwargs)
    episode = rollout(pd, env, seed, record=("observations",))
    env.close()
    used = episode.length if episode.terminated else max(1, episode.length // 2)
    raw = np.asarray(episode.observations[:used], np.float32)
    actions = pd.act(raw)
    states = raw if scale is None else ((raw - scale[0]) / scale[1]).astype(np.float32)
    g = discounted_cumsum(episode.rewards, agent.config.gamma)[:used]
    return {"pd_q": round(float(agent.q_values(states, actions).mean() / reward_scale), 4),
            "pd_q_actor": round(float(agent.q_values(states, agent.act(states)).mean() / reward_scale), 4),
            "pd_g": round(float(g.mean()), 4)}


def run_one(seed: int, steps: int, config: dict, eval_every: int = EVAL_EVERY,
            eval_episodes: int = EVAL_EPISODES) -> dict:
    """One DDPG run (the grid's task): training episodes, greedy evaluations (lengths and returns), critic
    diagnostics, a replayable check episode and the final actor (base64). ``config`` is DDPGConfig's fields
    plus ``env``, the task's arguments (:func:`make_env`), ``normalize`` = n > 0 to standardise every
    observation the agent sees by :func:`observation_scale` over n steps (seed ``seed + 1``), kept as
    ``observation_mean`` and ``observation_std``, ``train_env``, arguments that replace ``env``'s for the
    training episodes only (their start states, say: the evaluations stay on the task), ``demonstrations`` =
    ``{"steps", "n", "sigma"}`` to start the replay memory with the standing controller's n-step transitions
    (:func:`add_demonstrations`, seed ``seed + 2``; the result gains ``demo_steps``, ``demo_lengths`` and
    ``demo_cpu_s``), ``lead_in`` = ``{"steps", "sigma"}`` to start every training episode where the standing
    controller has led the robot (:class:`LeadIn`, seed ``seed + 3``), ``select_episodes`` = n to end the run
    with the actor of its best evaluation, picked on n greedy episodes of its own at each evaluation
    (:class:`~course_lib.results.best_actor.BestActor`, seeds from its ``SELECT_SEED``; the result gains
    ``best_step`` and ``select_returns``; the actor, the check episode and the diagnostics are then the best
    actor's), and ``reward_scale`` =
    c (default 1): the agent learns from
    c r (the same task in other units: every return scales by c, so the best policy is the same), while the
    evaluations and the check episode keep the task's own rewards (the training episodes' returns and the
    critic's ``q_mean`` are in the agent's units, c r). The result ends with :func:`greedy_diagnostics` of the
    check episode and :func:`standing_pd_diagnostics` from the check episode's start."""
    config = dict(config)
    env_kwargs, normalize = config.pop("env", None), config.pop("normalize", 0)
    train_kwargs = {**(env_kwargs or {}), **config.pop("train_env", {})}
    reward_scale = float(config.pop("reward_scale", 1.0))
    if not reward_scale > 0:
        raise ValueError(f"reward_scale must be positive, got {reward_scale}")
    demonstrations, lead_in = config.pop("demonstrations", None), config.pop("lead_in", None)
    select_episodes = int(config.pop("select_episodes", 0))
    with one_torch_thread():
        scale = observation_scale(train_kwargs, config, normalize, seed + 1) if normalize else None
        env = make_env(train_kwargs, scale)
        if lead_in:
            env = LeadIn(env, train_kwargs.get("torque_scale", 1.0), seed=seed + 3, **lead_in)
        if reward_scale != 1.0:
            env = gym.wrappers.TransformReward(env, lambda r: reward_scale * r)
        agent = DDPG(env.observation_space.shape[0], env.action_space.low, env.action_space.high, seed=seed,
                     **config)
        demonstrated = {} if not demonstrations else add_demonstrations(
            agent, env, train_kwargs.get("torque_scale", 1.0), seed=seed + 2, **demonstrations)
        evaluation = gym.wrappers.RecordEpisodeStatistics(make_env(env_kwargs, scale), buffer_length=10**6)
        tracker = None
        if select_episodes:
            selection = gym.vector.SyncVectorEnv([lambda: make_env(env_kwargs, scale)] * select_episodes)
            tracker = BestActor(agent, gym.vector.SyncVectorEnv([lambda: make_env(env_kwargs, scale)]), 1,
                                select_env=selection)
        history = train(agent, env, steps, seed=seed, eval_env=evaluation, eval_every=eval_every,
                        eval_episodes=eval_episodes, on_eval=tracker)
        env.close()
        evaluation.close()
        if tracker is not None:
            agent.actor.load_state_dict(tracker.best_state)
    lengths = np.array(evaluation.length_queue).reshape(len(history.eval_steps), eval_episodes)
    actor_state = pack_weights(agent.actor)
    result = {
        "episode_lengths": history.episode_lengths.tolist(),
        "episode_returns": [round(r, 4) for r in history.episode_returns.tolist()],
        "episode_end_steps": history.episode_end_steps.tolist(),
        "eval_steps": history.eval_steps.tolist(),
        "eval_returns": [round(r, 4) for r in history.eval_returns.tolist()],
        "eval_lengths": lengths.tolist(),
        "train_wall_s": round(history.wall_time, 1),
        "train_cpu_s": round(history.cpu_time, 1),
        "eval_wall_s": round(history.eval_time, 1),
        **demonstrated,
    }
    if tracker is not None:
        result.update(best_step=tracker.best_step, select_returns=[round(r, 4) for r in tracker.select_returns])
    for name in ("critic_loss", "q_mean"):
        if name in history.metrics:
            result[f"{name}_steps"], result[name] = block_means(history.update_steps, history.metrics[name],
                                                                METRIC_BLOCK)
    if scale is not None:
        result["observation_mean"], result["observation_std"] = (np.round(x, 6).tolist() for x in scale)
    result["check_length"], result["check_return"] = play(agent, CHECK_SEED, make_env(env_kwargs, scale))
    diagnosed = make_env(env_kwargs, scale)
    result.update(greedy_diagnostics(agent, diagnosed, CHECK_SEED, reward_scale))
    diagnosed.close()
    result.update(standing_pd_diagnostics(agent, env_kwargs, scale, CHECK_SEED, reward_scale))
    result["actor_state"] = actor_state
    return result


def compact(run: dict) -> dict:
    """A run as ``balance.json`` holds it: its training episodes as block means of :data:`METRIC_BLOCK` steps
    (every episode stays in the run's cache file only), without the actor's weights."""
    run = dict(run)
    run.pop("actor_state")
    run.pop("demo_lengths", None)
    ends = np.array(run.pop("episode_end_steps"))
    for name in ("lengths", "returns"):
        run["train_steps"], run[f"train_mean_{name}"] = block_means(ends, np.array(run.pop(f"episode_{name}")),
                                                                    METRIC_BLOCK)
    return run


def run_policy(run: dict):
    """A run's final actor as a policy on the task itself: its observations standardised as the run's were."""
    cfg = DDPGConfig(**{k: v for k, v in run["config"].items() if k in vars(DDPGConfig())})
    actor = Actor(27, [-1.0] * 12, [1.0] * 12, cfg.actor_hidden)
    actor.load_state_dict(read_weights(run["actor_state"]))
    return ActorPolicy(actor.eval(), run.get("observation_mean"), run.get("observation_std"))


def stood(policy, env: dict | None = None, episodes: int = STAND_EPISODES, seed: int = STAND_SEED) -> list[int]:
    """The lengths (steps) of ``episodes`` greedy episodes of ``policy`` on the task with the environment
    arguments ``env`` (a run's ``config["env"]``: its ``torque_scale``), from seeds ``seed``, ``seed + 1``, ...:
    1000 is the whole episode, 10 s."""
    return [play(policy, seed + k, make_env(env))[0] for k in range(episodes)]


def measured_run(run: dict, config: dict, seed: int) -> dict:
    """One run of ``config`` as ``balance.json`` reports it: its seed, its final actor's :func:`stood` episodes,
    whether it stands every one of them for the whole episode (``balances``) and the :func:`compact` run."""
    horizon = gym.make(ENV_ID).unwrapped.horizon
    lengths = stood(run_policy({**run, "config": config}), config.get("env"))
    return {"seed": seed, "stood": lengths, "balances": all(n == horizon for n in lengths), "run": compact(run)}


def kept_summary(runs: list[dict], seeds, config: dict) -> dict:
    """A kept cell (of ``config``) over its seeds: per seed its :func:`measured_run`; the count that balance, and
    the training CPU seconds."""
    rows = [measured_run(run, config, seed) for seed, run in zip(seeds, runs)]
    return {"config": config, "steps": KEPT_STEPS, "seeds": list(seeds), "stand_episodes": STAND_EPISODES,
            "stand_seed": STAND_SEED, "runs": rows, "balanced": sum(row["balances"] for row in rows),
            "train_cpu_s": [row["run"]["train_cpu_s"] for row in rows]}


def balance_files(cells: dict[str, list[dict]], kept: dict[str, list[dict]] | None = None,
                  best: dict[str, list[dict]] | None = None) -> dict:
    """``balance.json`` (the settings, the Table A.2 run with its training episodes as block means of
    :data:`METRIC_BLOCK` steps, the :func:`baselines`, and, once every seed of it has finished, the kept cell's
    :func:`kept_summary`, and as ``kept_best`` that of the same cell ending with its best actor) and the final
    actors ``actor_seed<S>.pt`` (Table A.2) and ``kept_actor_seed<S>.pt``,
    from the grids' finished runs (``cells`` and ``kept`` as :meth:`Grid.by_cell
    <course_lib.results.grid.Grid.by_cell>` gives them)."""
    actor = unpack_weights(cells["run"][0]["actor_state"])
    run = compact(cells["run"][0])
    results = {
        "env_id": ENV_ID,
        "steps": STEPS,
        "seed": SEED,
        "eval_every": EVAL_EVERY,
        "eval_episodes": EVAL_EPISODES,
        "config": {**vars(DDPGConfig()), **CONFIG},
        "run": run,
        "baselines": baselines(),
    }
    files = {f"actor_seed{SEED}.pt": actor}
    for key, name, config, cells_of in (("kept", KEPT, KEPT_CONFIG, kept), ("kept_best", KEPT_BEST,
                                                                           KEPT_BEST_CONFIG, best)):
        if cells_of and name in cells_of:
            results[key] = kept_summary(cells_of[name], KEPT_SEEDS, config)
            files.update({f"{key}_actor_seed{seed}.pt": unpack_weights(run["actor_state"])
                          for seed, run in zip(KEPT_SEEDS, cells_of[name])})
    return {**files, "balance.json": results}


REPORT = f"""\
One DDPG run (seed {SEED}) with DDPGConfig's defaults, which are the thesis' Table A.2 (actor 50-50, critic
100-100, Adam 1e-4 / 1e-3, gamma 0.99, tau 1e-3, batch 64, uniform replay of 1e6, OU noise theta 0.15 and sigma
0.2 with the environment's dt = 0.01 s, critic and actor learning from steps 1e4 and 3e4), for {STEPS} steps:
half the thesis' ~600 k if its "episodes" are steps (lesson 08 counts the run's episodes too), so that the run
fits well within an hour of one core (about 310 steps per CPU second once both networks learn, 1300 before, on
the course's 2-core machine).

Every {EVAL_EVERY} steps the greedy actor plays {EVAL_EPISODES} episodes; `balance.json` records their lengths
and returns, the mean length and return of the training episodes that ended in each block of {METRIC_BLOCK}
steps (every episode is in the run's cache file under `runs/`), block means of the critic's loss and predicted
value, and the episode lengths of three baselines played when the file is written (zero torque, the
`StandingPD` controller, and that controller with the run's exploration noise added to its actions), over
{BASELINE_EPISODES} seeded episodes each. The final actor is `actor_seed{SEED}.pt`.

**The kept cell, `{KEPT}`** (`balance.json`'s `kept`, once its every seed has finished): the changes that the
probes of `ddpg_balance_probes` kept, each measured there against the probe before it: torques of 0.2 of the
force limits (`torque_scale`), observations standardised over 10 000 exploration steps, Gaussian exploration
noise of std 0.1 (2 % of the limits), TD3's clipped double Q, target smoothing and delayed updates (Fujimoto et
al. 2018), and the replay memory started with 20 000 steps of the `StandingPD` controller plus Gaussian noise 0.05,
stored as 50-step transitions (`add_demonstrations`; demonstrations in the replay as in Vecerik et al. 2017); Table
A.2 for everything else. Seeds {", ".join(map(str, KEPT_SEEDS))}, {KEPT_STEPS} steps each (the demonstrations'
steps are not counted in them; `demo_steps` says how many), the same evaluations as above; each final actor then
plays {STAND_EPISODES} greedy episodes from seeds {STAND_SEED}.. (`stood`), and it *balances* when it stands every
one of them for the whole 10 s. Its actors are `kept_actor_seed<S>.pt` (observations standardised by the run's
`observation_mean` and `observation_std`: `load_kept_policy`).

**The same cell, best of 10, `{KEPT_BEST}`** (`balance.json`'s `kept_best`): the same runs (the same seeds and
training) ending with the actor of their best evaluation instead of the last, picked on 10 greedy episodes of its
own at each evaluation (`select_episodes`; seeds from `best_actor.SELECT_SEED`, never the 20 measured ones):
standard practice, as lesson 08's swing-up fix, not the thesis' protocol. Its actors are
`kept_best_actor_seed<S>.pt`."""

EXPERIMENT = Experiment(
    "ddpg_balance",
    grids=lambda: [Grid(run_one, {"run": CONFIG}, [SEED],
                        lambda name, config, seed: {"seed": seed, "steps": STEPS, "config": config},
                        key="seed={seed}"),
                   Grid(run_one, {KEPT: KEPT_CONFIG}, KEPT_SEEDS,
                        lambda name, config, seed: {"seed": seed, "steps": KEPT_STEPS, "config": config}),
                   Grid(run_one, {KEPT_BEST: KEPT_BEST_CONFIG}, KEPT_SEEDS,
                        lambda name, config, seed: {"seed": seed, "steps": KEPT_STEPS, "config": config})],
    summarize=balance_files,
    records=lambda: {"seed": SEED, "steps": STEPS, "kept cell": f"{KEPT}, seeds {list(KEPT_SEEDS)}, {KEPT_STEPS} steps each",
                     "best-of-10 cell": f"{KEPT_BEST}, the same seeds and steps",
                     "environment": ENV_ID, "torch": "1 thread"},
    report=REPORT,
)


def results_file() -> Path:
    return EXPERIMENT.file("balance.json")


def load(path: Path | None = None) -> dict:
    return EXPERIMENT.load("balance.json", path)


def load_actor(seed: int = SEED) -> Actor:
    """The committed run's final actor ``mu(s)``: ``load_actor()(torch.as_tensor(obs)[None])`` is the
    action; :class:`ActorPolicy` wraps it as a policy for :func:`course_lib.training.evaluate` or
    :func:`play`."""
    cfg = DDPGConfig(**load()["config"])
    actor = Actor(27, [-1.0] * 12, [1.0] * 12, cfg.actor_hidden)
    actor.load_state_dict(read_weights(results_file().with_name(f"actor_seed{seed}.pt")))
    return actor.eval()


def load_kept_policy(seed: int, cell: str = "kept") -> "ActorPolicy":
    """A kept cell's (``"kept"`` or ``"kept_best"``) committed actor of ``seed`` as a policy on the task (its
    observations standardised by the run's own scale, which ``balance.json`` holds); play it on
    ``make_env(KEPT_CONFIG["env"])``, the task at the cell's ``torque_scale``."""
    row = next(row for row in load()[cell]["runs"] if row["seed"] == seed)
    actor = Actor(27, [-1.0] * 12, [1.0] * 12, DDPGConfig().actor_hidden)
    actor.load_state_dict(read_weights(results_file().with_name(f"{cell}_actor_seed{seed}.pt")))
    return ActorPolicy(actor.eval(), row["run"]["observation_mean"], row["run"]["observation_std"])


class ActorPolicy:
    """An actor network as a :class:`~course_lib.training.Policy`: ``act(obs)`` is ``mu(obs)``, or
    ``mu((obs - mean) / std)`` for an actor that learned from standardised observations."""

    batched = True

    def __init__(self, actor: Actor, mean=None, std=None):
        self.actor = actor
        self.mean = None if mean is None else np.asarray(mean, np.float32)
        self.std = None if std is None else np.asarray(std, np.float32)

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        if self.mean is not None:
            obs = (obs - self.mean) / self.std
        with torch.no_grad():
            return self.actor(torch.as_tensor(obs)).numpy()


__all__ = [
    "BASELINES",
    "CONFIG",
    "ENV_ID",
    "EXPERIMENT",
    "REPORT",
    "SEED",
    "STEPS",
    "ActorPolicy",
    "Demonstrator",
    "LeadIn",
    "WithExplorationNoise",
    "KEPT",
    "KEPT_BEST",
    "KEPT_BEST_CONFIG",
    "KEPT_CONFIG",
    "KEPT_SEEDS",
    "KEPT_STEPS",
    "ZeroTorque",
    "balance_files",
    "compact",
    "baselines",
    "add_demonstrations",
    "greedy_diagnostics",
    "kept_summary",
    "standing_pd_diagnostics",
    "load",
    "load_actor",
    "load_kept_policy",
    "make_env",
    "measured_run",
    "n_step_transitions",
    "observation_scale",
    "play",
    "results_file",
    "run_one",
    "run_policy",
    "stood",
]
