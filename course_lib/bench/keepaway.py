"""Keepaway calibration and speed: ``python -m course_lib.bench keepaway [--episodes N] [--seed S]``.

Runs the benchmark keeper policies (Always Hold, Random, and Hand-coded with both hold thresholds: the 10 m of
Stone, Sutton & Kuhlmann (2005), whose rule the published 13.3 s measures, and the 5 m of the keepaway framework
0.6's ``HandCodedAgent.cc``) on ``course/Keepaway-v0`` (3 vs 2, 20 m x 20 m, noise on) and prints each policy's
mean hold time with its 95% confidence interval (1.96 standard errors) and standard deviation next to the figures
that the keepaway thesis ("Deep Reinforcement Learning in Keepaway Soccer", master's thesis, Table 4.1) quotes
from Stone et al. (2005), and the share of episodes ending with the ball out ("o") or taken ("t"). Target: every
mean within 20% of the published one (both Hand-coded versions against 13.3 s). It then prints the simulator's
throughput in simulated cycles per second on one core with the hand-coded policy (target: 10 000), measured over
the hand-coded calibration episodes (environment, skills, referee and policy all included), per second of this
process's CPU time (the target) and per second of wall-clock time (lower on a shared machine).
``--world-models`` makes every player decide from its own quantised, possibly stale world model
(``KeepawayEnv(world_models=True)``, see ``envs.keepaway.perception``), with the players' say/hear communication
unless ``--no-communication``; ``--sense-step`` sets the see interval. ``--policies`` runs a subset.
"""

from __future__ import annotations

import argparse
import datetime
import math
import platform
import time

import numpy as np

from course_lib.envs.keepaway import POLICY_NAMES, PUBLISHED_HOLD_TIMES, KeepawayEnv, hold_times, make_policy
from course_lib.envs.keepaway.perception import SENSE_STEP

TOLERANCE = 0.20
THROUGHPUT_TARGET = 10_000
NAMES = {"always_hold": "Always Hold", "random": "Random", "hand_coded": "Hand-coded 10 m",
         "hand_coded_5m": "Hand-coded 5 m"}
PUBLISHED = {**PUBLISHED_HOLD_TIMES, "hand_coded_5m": PUBLISHED_HOLD_TIMES["hand_coded"]}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m course_lib.bench keepaway", description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000, help="episodes per policy (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of each policy's first episode (the others follow on, as in one server game)")
    parser.add_argument("--world-models", action="store_true",
                        help="every player decides from its own noisy world model (KeepawayEnv(world_models=True))")
    parser.add_argument("--no-communication", action="store_true",
                        help="with --world-models: the players do not say or hear (KeepawayEnv(communication=False))")
    parser.add_argument("--sense-step", type=float, default=SENSE_STEP,
                        help=f"cycles between see messages with --world-models (default {SENSE_STEP})")
    parser.add_argument("--policies", nargs="+", choices=POLICY_NAMES, default=list(POLICY_NAMES),
                        help="which benchmark policies to run (default: all)")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.sense_step < 1:
        parser.error(f"--sense-step must be >= 1, got {args.sense_step}")
    talk = "no communication" if args.no_communication else "say/hear every cycle"
    perception = (f"players' world models (see every {args.sense_step:g} cycles, {talk})" if args.world_models
                  else "players read the true world")

    print(f"keepaway benchmark: 3 vs 2, 20 m x 20 m, noise on, {perception}, {args.episodes} episodes per "
          f"policy, seed {args.seed}")
    print(f"{datetime.datetime.now().isoformat(timespec='seconds')}, {platform.node()}, "
          f"{platform.processor() or platform.machine()}, python {platform.python_version()}")
    print(f"{'policy':<16} {'mean (s)':>9} {'95% CI':>7} {'std (s)':>8} {'published':>12} {'mean diff':>10} "
          f"{'ends o/t':>10}  within 20%")
    all_ok = True
    speed = speed_wall = 0.0
    for name in args.policies:
        pub_mean, pub_std = PUBLISHED[name]
        env = KeepawayEnv(world_models=args.world_models, communication=not args.no_communication,
                          sense_step=args.sense_step)
        policy = make_policy(name, env, seed=args.seed)
        start, start_cpu = time.perf_counter(), time.process_time()
        times, causes = hold_times(env, policy, args.episodes, args.seed)
        wall, cpu = time.perf_counter() - start, time.process_time() - start_cpu
        mean, std = float(times.mean()), float(times.std(ddof=1)) if len(times) > 1 else 0.0
        half = 1.96 * std / math.sqrt(len(times))
        diff = mean / pub_mean - 1.0
        ok = abs(diff) <= TOLERANCE
        all_ok &= ok
        ends = f"{np.mean(causes == 'o'):.2f}/{np.mean(causes == 't'):.2f}"
        print(f"{NAMES[name]:<16} {mean:>9.2f} {'+-' + format(half, '.2f'):>7} {std:>8.2f} "
              f"{pub_mean:>6.1f} +- {pub_std:<3.1f} {diff:>+9.1%} {ends:>10}  {'yes' if ok else 'NO'}")
        if name == "hand_coded":
            cycles = float(times.sum() * 10.0)  # hold time in s x 10 cycles/s
            speed, speed_wall = cycles / cpu, cycles / wall
    print(f"calibration target (every mean within 20%): {'met' if all_ok else 'NOT met'}; the published Hand-coded "
          f"13.3 s is the 10 m rule's (Stone et al. 2005), the 5 m row is the framework 0.6's rule against it")
    if speed > 0.0:
        print(f"throughput, hand-coded keepers, one core: {speed:,.0f} simulated cycles per CPU second, "
              f"{speed_wall:,.0f} per wall-clock second "
              f"(target {THROUGHPUT_TARGET:,}: {'met' if speed >= THROUGHPUT_TARGET else 'NOT met'} by CPU time)")
    return 0
