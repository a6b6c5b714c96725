"""Keepaway calibration and speed: ``python -m course_lib.bench keepaway [--episodes N] [--seed S]``.

Runs the benchmark keeper policies (Always Hold, Random, and Hand-coded with both hold thresholds: the 10 m of
Stone, Sutton & Kuhlmann (2005), whose rule the published 13.3 s measures, and the 5 m of the keepaway framework
0.6's ``HandCodedAgent.cc``) on ``course/Keepaway-v2`` (3 vs 2, 20 m x 20 m, noise on) and prints each policy's
mean hold time with its 95% confidence interval (1.96 standard errors) and standard deviation next to the figures
that the keepaway thesis ("Deep Reinforcement Learning in Keepaway Soccer", master's thesis, Table 4.1) quotes
from Stone et al. (2005), and the share of episodes ending with the ball out ("o") or taken ("t"). Target: every
mean within 20% of the published one (both Hand-coded versions against 13.3 s), and on a line of its own the three
rules whose figures are published (Always Hold, Random, Hand-coded 10 m: issue 32's target). It then prints the simulator's
throughput in simulated cycles per second on one core with the hand-coded policy, measured over
``--speed-episodes`` Hand-coded 10 m episodes in each perception mode, the two modes interleaved in rounds in
one process so that both meet the same load (environment, skills, referee and policy all included), per second
of this process's CPU time and per second of wall-clock time (lower on a shared machine), and the ratio of the
two modes' CPU-time rates. Targets (issue 32): 10 000 cycles per CPU second with the players' world models, and at
least 0.75 times the true world's rate measured in the same run.
By default every player decides from its own quantised, possibly stale world model (``KeepawayEnv()``, see
``envs.keepaway.perception``), with the players' say/hear communication unless ``--no-communication``;
``--sense-step`` sets the see interval. ``--true-world`` lets the players read the true world instead
(``KeepawayEnv(world_models=False)``). ``--policies`` runs a subset.

``--learned N`` calibrates with a learned policy instead: it trains the keepaway thesis' champion DQN
(Table 6.8 and Listing B.1: 13-200-30-3, minibatch 64, memory 10 000, gamma 1, epsilon linear from 1 to 0.005
over 15 000 episodes, DeepMind RMSProp with learning rate 1e-4 and rho 0.9, squared error without clipping, no
target network, learning from episode 300 on, one minibatch step per decision) for N episodes as the thesis'
homogeneous team, one network and memory for the keepers (``course_lib.agents.dqn_team``: each keeper's
transitions from its own decision to its next one, rewarded as the keepaway framework's ``keeperReward``), on
the raw state variables (``scale_obs=False``: the thesis describes no scaling of the network's inputs), in the
perception mode that ``--true-world`` picks (world models by default), then evaluates it greedily over
``--episodes`` episodes (300 is the issue's choice) in that mode and in the other one, and flags a mean above 40 s
(in the mode it trained in) as a likely exploit of the simulator. The thesis' keepers perceived through their own
world models, so ``--learned N`` (world models, the default) is the like-for-like comparison; the second
evaluation shows how much of a learned team's hold time rests on perfect perception. The thesis' champion held 18.4 s +- 1.3 after 25 000
episodes, over 17 s from 6 000 on. On the course's 2-core VM 6000 episodes take 2-5 CPU minutes and the whole
25 000 about 107 with the true world and 54 with world models (the README gives the figures); ``--save PATH``
writes the trained network (``DQN.save``) so that it can be inspected without training it again.
"""

from __future__ import annotations

import argparse
import datetime
import functools
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

from course_lib.agents.dqn_team import (
    EXPLORATION_EPISODES,
    FINAL_EPSILON,
    LEARN_AFTER_EPISODES,
    DQNTeam,
    train_episodes,
)
from course_lib.envs.keepaway import POLICY_NAMES, PUBLISHED_HOLD_TIMES, KeepawayEnv, hold_times, make_policy
from course_lib.envs.keepaway.perception import SENSE_STEP
from course_lib.schedules import linear_schedule

TOLERANCE = 0.20
THROUGHPUT_TARGET = 10_000       # simulated cycles per CPU second, world-model mode (issue 32)
SPEED_RATIO_TARGET = 0.75        # world-model mode's rate / the true world's, in the same run (issue 32)
NAMES = {"always_hold": "Always Hold", "random": "Random", "hand_coded": "Hand-coded 10 m",
         "hand_coded_5m": "Hand-coded 5 m"}
PUBLISHED = {**PUBLISHED_HOLD_TIMES, "hand_coded_5m": PUBLISHED_HOLD_TIMES["hand_coded"]}
THESIS_CHAMPION = (18.4, 1.3)
EXPLOIT_HOLD_TIME = 40.0


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m course_lib.bench keepaway", description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000, help="episodes per policy (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of each policy's first episode (the others follow on, as in one server game)")
    parser.add_argument("--world-models", action="store_true",
                        help="the default perception (kept so that commands written before it became the default "
                             "still run)")
    parser.add_argument("--true-world", action="store_true",
                        help="the players read the true world (KeepawayEnv(world_models=False)) instead of deciding "
                             "from their own noisy world models (the default)")
    parser.add_argument("--no-communication", action="store_true",
                        help="with world models: the players do not say or hear (KeepawayEnv(communication=False))")
    parser.add_argument("--sense-step", type=float, default=SENSE_STEP,
                        help=f"cycles between see messages with world models (default {SENSE_STEP})")
    parser.add_argument("--policies", nargs="+", choices=POLICY_NAMES, default=list(POLICY_NAMES),
                        help="which benchmark policies to run (default: all)")
    parser.add_argument("--speed-episodes", type=int, default=200, metavar="N",
                        help="Hand-coded episodes per perception mode for the throughput lines (default 200; 0: none)")
    parser.add_argument("--learned", type=int, default=0, metavar="N",
                        help="instead: train the thesis' champion DQN for N episodes, evaluate it over --episodes")
    parser.add_argument("--save", metavar="PATH",
                        help="with --learned: write the trained network to PATH (DQN.save) before evaluating it")
    args = parser.parse_args(argv)
    if args.world_models and args.true_world:
        parser.error("--world-models and --true-world pick different perceptions: give one")
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.sense_step < 1:
        parser.error(f"--sense-step must be >= 1, got {args.sense_step}")
    if args.speed_episodes < 0:
        parser.error(f"--speed-episodes must be >= 0, got {args.speed_episodes}")
    if args.learned < 0:
        parser.error(f"--learned must be >= 0 episodes, got {args.learned}")
    if args.save and not args.learned:
        parser.error("--save writes the network that --learned N trains: give --learned N too")
    if args.save and not Path(args.save).parent.is_dir():  # checked before hours of training, not after
        parser.error(f"--save {args.save}: the folder {Path(args.save).parent} does not exist")
    talk = "no communication" if args.no_communication else "say/hear every cycle"
    perception = (f"players' world models (see every {args.sense_step:g} cycles, {talk})" if not args.true_world
                  else "players read the true world")

    print(f"keepaway benchmark: 3 vs 2, 20 m x 20 m, noise on, {perception}, {args.episodes} episodes per "
          f"policy, seed {args.seed}")
    print(f"{datetime.datetime.now().isoformat(timespec='seconds')}, {platform.node()}, "
          f"{platform.processor() or platform.machine()}, python {platform.python_version()}")
    make_env = functools.partial(KeepawayEnv, world_models=not args.true_world,
                                 communication=not args.no_communication, sense_step=args.sense_step)
    if args.learned:  # the thesis' network read the raw state variables (metres, degrees)
        return learned_calibration(functools.partial(make_env, scale_obs=False), args.learned, args.episodes,
                                   args.seed, args.save)
    print(f"{'policy':<16} {'mean (s)':>9} {'95% CI':>7} {'std (s)':>8} {'published':>12} {'mean diff':>10} "
          f"{'ends o/t':>10}  within 20%")
    all_ok, published_ok = True, {}
    for name in args.policies:
        pub_mean, pub_std = PUBLISHED[name]
        env = make_env()
        policy = make_policy(name, env, seed=args.seed)
        times, causes = hold_times(env, policy, args.episodes, args.seed)
        mean, std = float(times.mean()), float(times.std(ddof=1)) if len(times) > 1 else 0.0
        half = 1.96 * std / math.sqrt(len(times))
        diff = mean / pub_mean - 1.0
        ok = abs(diff) <= TOLERANCE
        all_ok &= ok
        if name in PUBLISHED_HOLD_TIMES:   # the rules the published figures measure (Hand-coded: the 10 m one)
            published_ok[name] = ok
        ends = f"{np.mean(causes == 'o'):.2f}/{np.mean(causes == 't'):.2f}"
        print(f"{NAMES[name]:<16} {mean:>9.2f} {'+-' + format(half, '.2f'):>7} {std:>8.2f} "
              f"{pub_mean:>6.1f} +- {pub_std:<3.1f} {diff:>+9.1%} {ends:>10}  {'yes' if ok else 'NO'}")
    print(f"calibration target (every mean within 20%): {'met' if all_ok else 'NOT met'}; the published Hand-coded "
          f"13.3 s is the 10 m rule's (Stone et al. 2005), the 5 m row is the framework 0.6's rule against it")
    if published_ok:
        rows = ", ".join(NAMES[name] for name in published_ok)
        print(f"the published benchmarks' rules ({rows}) within 20%: "
              f"{'met' if all(published_ok.values()) else 'NOT met'}")
    if args.speed_episodes:
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        rates = throughput(args.speed_episodes, args.seed)
        print(f"throughput measured on {os.cpu_count()} CPUs at a load average of {load:.1f} (1 minute, at the "
              f"start): CPU-time rates fall on a busy machine too (shared caches and cores), the ratio less")
        for world_models in (True, False):
            cpu_rate, wall_rate = rates[world_models]
            target = (f"target {THROUGHPUT_TARGET:,}: {'met' if cpu_rate >= THROUGHPUT_TARGET else 'NOT met'}"
                      if world_models else "the reference for the ratio")
            print(f"throughput, {'world-model' if world_models else 'true-world'} mode, Hand-coded 10 m keepers, "
                  f"one core: {cpu_rate:,.0f} simulated cycles per CPU second, {wall_rate:,.0f} per wall-clock "
                  f"second ({target})")
        ratio = rates[True][0] / rates[False][0]
        print(f"throughput ratio, world models / true world, by CPU time in this run: {ratio:.3f} (target "
              f"{SPEED_RATIO_TARGET}: {'met' if ratio >= SPEED_RATIO_TARGET else 'NOT met'})")
    return 0


def throughput(episodes: int, seed: int, rounds: int = 4) -> dict[bool, tuple[float, float]]:
    """Simulated cycles per CPU second and per wall-clock second of ``episodes`` Hand-coded 10 m episodes in each
    perception mode (``{world_models: (cpu rate, wall rate)}``), run in ``rounds`` interleaved blocks (the same
    episodes in both modes' block order, one environment per mode) so that a change of the machine's load during
    the run meets both modes alike; one episode per mode runs first, uncounted (it loads, or the first time on a
    machine compiles, the compiled kernels of ``envs.keepaway``)."""
    envs = {mode: KeepawayEnv(world_models=mode) for mode in (True, False)}
    policies = {mode: make_policy("hand_coded", env, seed=seed) for mode, env in envs.items()}
    for mode in envs:   # uncounted: the compiled kernels' first call (compiled once per machine, then loaded)
        hold_times(envs[mode], policies[mode], 1, seed)
    totals = {mode: [0.0, 0.0, 0.0] for mode in envs}   # cycles, CPU seconds, wall seconds
    sizes = [episodes // rounds + (r < episodes % rounds) for r in range(rounds)]
    for r, size in enumerate(s for s in sizes if s):
        for mode in envs:
            start, start_cpu = time.perf_counter(), time.process_time()
            times, _ = hold_times(envs[mode], policies[mode], size, seed + r)
            totals[mode][1] += time.process_time() - start_cpu
            totals[mode][2] += time.perf_counter() - start
            totals[mode][0] += float(times.sum() * 10.0)   # hold time in s x 10 cycles/s
    return {mode: (cycles / cpu, cycles / wall) for mode, (cycles, cpu, wall) in totals.items()}


class _Tally:
    """A policy wrapper that counts the actions it returns (the share of HoldBall among the decisions)."""

    def __init__(self, policy, n_actions: int) -> None:
        self.policy, self.counts = policy, np.zeros(n_actions, dtype=np.int64)

    def act(self, obs: np.ndarray, explore: bool = False) -> int:
        action = int(self.policy.act(obs, explore=False))
        self.counts[action] += 1
        return action


def learned_calibration(make_env, episodes: int, eval_episodes: int, seed: int, save: str | None = None) -> int:
    """Train the champion for ``episodes`` episodes on ``make_env()``, evaluate it greedily in the perception mode it
    trained in and in the other one (``make_env(world_models=...)``), print both against the thesis; ``save``: a
    path for the trained network (the homogeneous team's one :class:`DQN`), to inspect it later."""
    import torch

    torch.set_num_threads(1)
    start_cpu = time.process_time()
    env = make_env()
    trained_with_models = env.world_models
    team = DQNTeam(env.observation_space.shape[0], env.action_space.n, env.n_keepers, seed=seed)
    train_times = np.array(train_episodes(env, team, 0, episodes, seed, learn_after=LEARN_AFTER_EPISODES))
    cpu = time.process_time() - start_cpu
    if save:
        team.agent(0).save(save)
        print(f"trained network written to {save} (load it with DQN.load)")
    last = train_times[-min(100, episodes):]
    print(f"champion DQN: {episodes} training episodes with {_perception(trained_with_models)} in {cpu / 60:.1f} CPU "
          f"minutes (epsilon at the end {linear_schedule(episodes, 1.0, FINAL_EPSILON, EXPLORATION_EPISODES):.3f}); "
          f"training hold time over the last {len(last)}: {last.mean():.2f} s")
    means = {}
    for with_models in (trained_with_models, not trained_with_models):
        env = make_env(world_models=with_models)
        tally = _Tally(team.agent(0), env.action_space.n)  # a homogeneous team of single states: one network
        times, causes = hold_times(env, tally, eval_episodes, seed + 1_000_000)
        mean, std = float(times.mean()), float(times.std(ddof=1)) if len(times) > 1 else 0.0
        means[with_models] = mean
        share = tally.counts / max(tally.counts.sum(), 1)
        print(f"greedy evaluation over {eval_episodes} episodes with {_perception(with_models)}"
              f"{' (as trained)' if with_models == trained_with_models else ''}: {mean:.2f} s "
              f"+-{1.96 * std / math.sqrt(len(times)):.2f} (95% CI), std {std:.2f}, ends o/t "
              f"{np.mean(causes == 'o'):.2f}/{np.mean(causes == 't'):.2f}, decisions hold {share[0]:.1%} / pass "
              f"{1 - share[0]:.1%}")
    mean = means[trained_with_models]
    flag = (f"LIKELY EXPLOIT: above {EXPLOIT_HOLD_TIME:g} s" if mean > EXPLOIT_HOLD_TIME
            else f"no exploit flag (<= {EXPLOIT_HOLD_TIME:g} s)")
    print(f"thesis' champion: {THESIS_CHAMPION[0]} +- {THESIS_CHAMPION[1]} s after 25 000 episodes (over 17 s from "
          f"6 000 on), its players perceiving through their own world models; as trained here: {flag}")
    return 0


def _perception(world_models: bool) -> str:
    return "the players' world models" if world_models else "players reading the true world"
