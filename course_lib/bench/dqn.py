"""DQN on CartPole-v1, ours next to Stable-Baselines3: ``python -m course_lib.bench dqn [--seeds N]``.

For each seed it trains :class:`course_lib.agents.dqn.DQN` and Stable-Baselines3's ``DQN`` one after the other
(so both see the same load on a shared machine) with the RL Zoo hyper-parameters for CartPole-v1: learning
rate 2.3e-3, batch 64, buffer 100 000, learning starts 1000, gamma 0.99, target update interval 10 environment
steps, train frequency 256, 128 gradient steps, exploration fraction 0.16, final epsilon 0.04, network
[256, 256] (Huber loss, Adam, gradient norm clipped at 10, SB3's defaults). SB3 copies the target network
every 10 environment steps, but its weights only change in the bursts of 128 gradient steps every 256
environment steps, so the target is the online network as it was at the start of each burst: ours does the
same with a hard copy every 128 gradient steps. Both greedy policies are evaluated on 10 episodes every
``--eval-every`` steps with the same function (:func:`course_lib.agents.dqn.evaluate`); evaluation time is not
counted.

Ours runs twice per seed: with SB3's network [256, 256] (the same work, so the time ratio measures the
implementation) and with [128, 128] (``--ours-hidden`` chooses). Printed per seed: environment steps until the
greedy evaluation return first reaches 475, the final evaluation return, the training wall-clock time and
process CPU time, and the ratios ours / SB3. Target: ours reaches 475 within 50 000 steps on at least 4 of 5
seeds, in at most half of SB3's wall time. Both run with ``torch.set_num_threads(1)`` and
``torch.set_flush_denormal(True)`` (tiny Adam second moments otherwise become denormal floats, which makes
every optimiser step of both libraries several times slower; ``--keep-denormals`` turns it off). On a machine
shared with other jobs wall time is noisy: the CPU-time ratio is steadier.

Benchmarks note: Stable-Baselines3 is a benchmark-only dependency, kept out of the course's requirements.
Install it in its own virtual environment that sees the course's packages without changing their versions::

    python -m venv --system-site-packages .venv-sb3
    .venv-sb3/bin/pip install stable-baselines3 torch==2.13.0 gymnasium==1.4.0
    .venv-sb3/bin/python -m course_lib.bench dqn --seeds 5

(stable-baselines3 2.9.2 accepts torch 2.13.0 and gymnasium 1.4.0). ``--skip-sb3`` runs ours alone.
"""

from __future__ import annotations

import argparse
import datetime
import platform
import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch

from course_lib.agents.dqn import DQN
from course_lib.training import evaluate, train

ENV_ID = "CartPole-v1"
THRESHOLD = 475.0
ZOO = dict(
    learning_rate=2.3e-3,
    batch_size=64,
    buffer_size=100_000,
    learning_starts=1000,
    gamma=0.99,
    target_update_interval=10,
    train_freq=256,
    gradient_steps=128,
    exploration_fraction=0.16,
    exploration_final_eps=0.04,
    net_arch=[256, 256],
)
INSTALL_HINT = (
    "Stable-Baselines3 is not installed in this Python. It is a benchmark-only dependency; install it in a "
    "separate virtual environment:\n"
    "    python -m venv --system-site-packages .venv-sb3\n"
    "    .venv-sb3/bin/pip install stable-baselines3 torch==2.13.0 gymnasium==1.4.0\n"
    "and run .venv-sb3/bin/python -m course_lib.bench dqn (or pass --skip-sb3 to run ours alone)."
)


@dataclass
class Run:
    """One training run's figures: steps to the threshold (None if never), final return, wall and CPU s."""

    steps_to_threshold: int | None
    final_return: float
    wall: float
    cpu: float


def ours_config(steps: int, hidden: tuple[int, ...]) -> dict:
    """The RL Zoo hyper-parameters in :class:`~course_lib.agents.dqn.DQNConfig` terms."""
    return dict(
        hidden=hidden,
        learning_rate=ZOO["learning_rate"],
        batch_size=ZOO["batch_size"],
        buffer_size=ZOO["buffer_size"],
        learning_starts=ZOO["learning_starts"],
        gamma=ZOO["gamma"],
        train_freq=ZOO["train_freq"],
        gradient_steps=ZOO["gradient_steps"],
        target_update="hard",
        target_update_interval=ZOO["gradient_steps"],  # one copy per burst, as SB3's 10-step copies amount to
        epsilon_start=1.0,
        epsilon_end=ZOO["exploration_final_eps"],
        epsilon_steps=int(ZOO["exploration_fraction"] * steps),
        loss="huber",
        optimizer="adam",
        max_grad_norm=10.0,
    )


def eval_env() -> gym.vector.VectorEnv:
    return gym.vector.SyncVectorEnv([lambda: gym.make(ENV_ID) for _ in range(10)])


def run_ours(seed: int, steps: int, eval_every: int, hidden: tuple[int, ...]) -> Run:
    agent = DQN(4, 2, seed=seed, **ours_config(steps, hidden))
    history = train(agent, gym.make(ENV_ID), steps, seed=seed, eval_env=eval_env(), eval_every=eval_every)
    return Run(
        history.steps_to_return(THRESHOLD),
        float(history.eval_returns[-1]),
        history.wall_time,
        history.cpu_time,
    )


class Greedy:
    """A Stable-Baselines3 model's deterministic policy, as a course :class:`~course_lib.training.Policy`."""

    batched = True

    def __init__(self, model):
        self.model = model

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        return self.model.predict(obs, deterministic=not explore)[0]


def run_sb3(seed: int, steps: int, eval_every: int) -> Run:
    from stable_baselines3 import DQN as SB3DQN  # imported here: SB3 is optional
    from stable_baselines3.common.callbacks import BaseCallback

    class Evaluate(BaseCallback):
        """Greedy evaluation every ``eval_every`` steps with the same function as ours; its time is
        recorded."""

        def __init__(self):
            super().__init__()
            self.env, self.records, self.wall, self.cpu = eval_env(), [], 0.0, 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0 or self.num_timesteps >= steps:
                t0, c0 = time.perf_counter(), time.process_time()
                returns = evaluate(
                    Greedy(self.model),
                    self.env,
                    10,
                    len(self.records),
                )
                self.records.append((self.num_timesteps, float(np.mean(returns))))
                self.wall += time.perf_counter() - t0
                self.cpu += time.process_time() - c0
            return True

    hyper = {key: value for key, value in ZOO.items() if key != "net_arch"}
    model = SB3DQN(
        "MlpPolicy", gym.make(ENV_ID), policy_kwargs=dict(net_arch=ZOO["net_arch"]), seed=seed, **hyper
    )
    callback = Evaluate()
    start, start_cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps, callback=callback)
    wall, cpu = time.perf_counter() - start - callback.wall, time.process_time() - start_cpu - callback.cpu
    records = np.array(callback.records)
    hits = np.flatnonzero(records[:, 1] >= THRESHOLD)
    return Run(int(records[hits[0], 0]) if hits.size else None, float(records[-1, 1]), wall, cpu)


def _fmt_steps(run: Run) -> str:
    return "never" if run.steps_to_threshold is None else str(run.steps_to_threshold)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m course_lib.bench dqn", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--seeds", type=int, default=5, help="number of seeds, 0..N-1 (default 5)")
    parser.add_argument(
        "--steps", type=int, default=50_000, help="environment steps per run (default 50 000)"
    )
    parser.add_argument(
        "--eval-every", type=int, default=2500, help="steps between evaluations (default 2500)"
    )
    parser.add_argument(
        "--ours-hidden",
        nargs="+",
        default=["256,256", "128,128"],
        help="hidden widths of our network, one run per entry (default: 256,256 = SB3's, and 128,128)",
    )
    parser.add_argument("--skip-sb3", action="store_true", help="run ours only")
    parser.add_argument("--keep-denormals", action="store_true", help="do not flush denormal floats to zero")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.steps < 1 or args.eval_every < 1:
        parser.error("--seeds, --steps and --eval-every must be positive")
    try:
        variants = [tuple(int(h) for h in entry.split(",")) for entry in args.ours_hidden]
    except ValueError:
        parser.error(f"--ours-hidden takes comma-separated integers such as 256,256, got {args.ours_hidden}")
    if not args.skip_sb3:
        try:
            import stable_baselines3
        except ImportError:
            print(INSTALL_HINT)
            return 2
    torch.set_num_threads(1)
    torch.set_flush_denormal(not args.keep_denormals)

    peer = "skipped" if args.skip_sb3 else f"stable-baselines3 {stable_baselines3.__version__}"
    print(
        f"DQN benchmark on {ENV_ID}: {args.seeds} seeds x {args.steps} steps, greedy evaluation of 10 "
        f"episodes every {args.eval_every} steps, threshold {THRESHOLD:.0f}, RL Zoo hyper-parameters"
    )
    print(
        f"{datetime.datetime.now().isoformat(timespec='seconds')}, {platform.node()}, python "
        f"{platform.python_version()}, torch {torch.__version__}, gymnasium {gym.__version__}, {peer}, "
        f"1 torch thread, flush denormals {'off' if args.keep_denormals else 'on'}"
    )
    print(
        f"{'seed':>4}  {'agent':<16} {'to 475':>7} {'final':>6} {'wall s':>7} {'cpu s':>7}  "
        f"{'wall/SB3':>8} {'cpu/SB3':>8}"
    )
    names = [f"ours {','.join(map(str, h))}" for h in variants]
    runs: dict[str, list[Run]] = {name: [] for name in names + ["SB3 256,256"]}
    for seed in range(args.seeds):
        for name, hidden in zip(names, variants):
            runs[name].append(run_ours(seed, args.steps, args.eval_every, hidden))
        if not args.skip_sb3:
            runs["SB3 256,256"].append(run_sb3(seed, args.steps, args.eval_every))
        sb3 = runs["SB3 256,256"][-1] if not args.skip_sb3 else None
        for name in names + ([] if args.skip_sb3 else ["SB3 256,256"]):
            run = runs[name][-1]
            ratios = f"{run.wall / sb3.wall:>8.2f} {run.cpu / sb3.cpu:>8.2f}" if sb3 else f"{'-':>8} {'-':>8}"
            print(
                f"{seed:>4}  {name:<16} {_fmt_steps(run):>7} {run.final_return:>6.1f} {run.wall:>7.1f} "
                f"{run.cpu:>7.1f}  {ratios}",
                flush=True,
            )

    print("summary (time ratios are of the totals over seeds):")
    for name, results in runs.items():
        if not results:
            continue
        reached = sum(r.steps_to_threshold is not None and r.steps_to_threshold <= 50_000 for r in results)
        line = (
            f"  {name:<16} reached {THRESHOLD:.0f} within 50 000 steps on {reached} of {len(results)} seeds, "
            f"mean final return {np.mean([r.final_return for r in results]):.1f}"
        )
        if not args.skip_sb3 and not name.startswith("SB3"):
            wall = sum(r.wall for r in results) / sum(r.wall for r in runs["SB3 256,256"])
            cpu = sum(r.cpu for r in results) / sum(r.cpu for r in runs["SB3 256,256"])
            met = reached >= 0.8 * len(results) and wall <= 0.5
            line += f", wall / SB3 {wall:.2f}, CPU / SB3 {cpu:.2f}: target {'met' if met else 'NOT met'}"
        print(line)
    return 0
