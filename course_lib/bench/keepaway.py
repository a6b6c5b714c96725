"""Keepaway calibration and speed: ``python -m course_lib.bench keepaway [--episodes N] [--seed S]``.

Runs the three benchmark keeper policies (Always Hold, Random, Hand-coded) on ``course/Keepaway-v0`` (3 vs 2,
20 m x 20 m, noise on) and prints each policy's mean and standard deviation of hold time next to the figures
that the keepaway thesis ("Deep Reinforcement Learning in Keepaway Soccer", master's thesis, Table 4.1) quotes
from Stone, Sutton & Kuhlmann (2005). Target: every mean within 20% of the published one. It then prints the
simulator's throughput in simulated cycles per second on one core with the hand-coded policy (target: 10 000),
measured over the hand-coded calibration episodes (environment, skills, referee and policy all included), per
second of this process's CPU time (the target) and per second of wall-clock time (lower on a shared machine).
``--world-models`` makes every player decide from its own quantised, possibly stale world model
(``KeepawayEnv(world_models=True)``, see ``envs.keepaway.perception``), with the players' say/hear communication
unless ``--no-communication``; ``--sense-step`` sets the see interval.
"""

from __future__ import annotations

import argparse
import datetime
import platform
import time

import numpy as np

from course_lib.envs.keepaway import PUBLISHED_HOLD_TIMES, KeepawayEnv, hold_times, make_policy
from course_lib.envs.keepaway.perception import SENSE_STEP

TOLERANCE = 0.20
THROUGHPUT_TARGET = 10_000
NAMES = {"always_hold": "Always Hold", "random": "Random", "hand_coded": "Hand-coded"}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m course_lib.bench keepaway", description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000, help="episodes per policy (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="episode e of a policy resets with seed + e")
    parser.add_argument("--world-models", action="store_true",
                        help="every player decides from its own noisy world model (KeepawayEnv(world_models=True))")
    parser.add_argument("--no-communication", action="store_true",
                        help="with --world-models: the players do not say or hear (KeepawayEnv(communication=False))")
    parser.add_argument("--sense-step", type=float, default=SENSE_STEP,
                        help=f"cycles between see messages with --world-models (default {SENSE_STEP})")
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
    print(f"{'policy':<12} {'mean (s)':>9} {'std (s)':>8} {'published':>12} {'mean diff':>10} "
          f"{'ends o/t':>10}  within 20%")
    all_ok = True
    speed = speed_wall = 0.0
    for name, (pub_mean, pub_std) in PUBLISHED_HOLD_TIMES.items():
        env = KeepawayEnv(world_models=args.world_models, communication=not args.no_communication,
                       sense_step=args.sense_step)
        policy = make_policy(name, env, seed=args.seed)
        start, start_cpu = time.perf_counter(), time.process_time()
        times, causes = hold_times(env, policy, args.episodes, args.seed)
        wall, cpu = time.perf_counter() - start, time.process_time() - start_cpu
        mean, std = float(times.mean()), float(times.std(ddof=1)) if len(times) > 1 else 0.0
        diff = mean / pub_mean - 1.0
        ok = abs(diff) <= TOLERANCE
        all_ok &= ok
        ends = f"{np.mean(causes == 'o'):.2f}/{np.mean(causes == 't'):.2f}"
        print(f"{NAMES[name]:<12} {mean:>9.2f} {std:>8.2f} {pub_mean:>6.1f} +- {pub_std:<3.1f} {diff:>+9.1%} "
              f"{ends:>10}  {'yes' if ok else 'NO'}")
        if name == "hand_coded":
            cycles = float(times.sum() * 10.0)  # hold time in s x 10 cycles/s
            speed, speed_wall = cycles / cpu, cycles / wall
    print(f"calibration target (every mean within 20%): {'met' if all_ok else 'NOT met'}")
    print(f"throughput, hand-coded keepers, one core: {speed:,.0f} simulated cycles per CPU second, "
          f"{speed_wall:,.0f} per wall-clock second "
          f"(target {THROUGHPUT_TARGET:,}: {'met' if speed >= THROUGHPUT_TARGET else 'NOT met'} by CPU time)")
    return 0
