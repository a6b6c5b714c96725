"""Pieces the benchmarks share (a module with a leading underscore, so ``python -m course_lib.bench`` does not
list it): an SB3 model as a course policy, Stable-Baselines3 training stopped at an exact step with greedy
evaluations whose time is taken off, the install hint, and steps-to-threshold statistics with "never"."""

from __future__ import annotations

import time
from typing import Protocol

import numpy as np

from course_lib.training import evaluate


def install_hint(bench: str) -> str:
    """What to print when Stable-Baselines3 is missing from the Python that runs ``bench``."""
    return (
        "Stable-Baselines3 is not installed in this Python. It is a benchmark-only dependency; install it in "
        "a separate virtual environment:\n"
        "    python -m venv --system-site-packages .venv-sb3\n"
        "    .venv-sb3/bin/pip install stable-baselines3 torch==2.13.0 gymnasium==1.4.0\n"
        f"and run .venv-sb3/bin/python -m course_lib.bench {bench} (or pass --skip-sb3 to run ours alone)."
    )


def set_up(bench: str, with_sb3: bool, keep_denormals: bool) -> str | None:
    """What every benchmark does first: one torch thread, denormal floats flushed to zero unless kept, and the
    peer's description (``"stable-baselines3 X.Y.Z"`` or ``"SB3 not run"``); None, after printing the install
    hint, when Stable-Baselines3 is wanted but missing."""
    import torch

    peer = "SB3 not run"
    if with_sb3:
        try:
            import stable_baselines3
        except ImportError:
            print(install_hint(bench))
            return None
        peer = f"stable-baselines3 {stable_baselines3.__version__}"
    torch.set_num_threads(1)
    torch.set_flush_denormal(not keep_denormals)
    return peer


class Greedy:
    """A Stable-Baselines3 model's deterministic policy, as a course :class:`~course_lib.training.Policy`."""

    batched = True

    def __init__(self, model):
        self.model = model

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        return self.model.predict(obs, deterministic=not explore)[0]


def learn_with_evaluations(
    model, steps: int, eval_every: int, eval_env, episodes: int
) -> tuple[np.ndarray, float, float]:
    """Train the SB3 ``model`` for exactly ``steps`` environment steps (a callback stops it there; checked),
    evaluating its greedy policy with :func:`course_lib.training.evaluate` on ``episodes`` episodes of
    ``eval_env`` every ``eval_every`` steps and at the end, with episode seeds 0, 1, ... as
    :func:`course_lib.training.train` uses.

    Returns ``(records, cpu, wall)``: ``records`` of shape ``(evaluations, 2)`` holds (step, mean return);
    ``cpu`` and ``wall`` are the training's process CPU and wall-clock seconds, the evaluations' taken off.
    """
    from stable_baselines3.common.callbacks import BaseCallback  # imported here: SB3 is optional

    class EvaluateAndStop(BaseCallback):
        def __init__(self):
            super().__init__()
            self.records, self.wall, self.cpu = [], 0.0, 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0 or self.num_timesteps >= steps:
                t0, c0 = time.perf_counter(), time.process_time()
                returns = evaluate(Greedy(self.model), eval_env, episodes, seed=len(self.records))
                self.records.append((self.num_timesteps, float(np.mean(returns))))
                self.wall += time.perf_counter() - t0
                self.cpu += time.process_time() - c0
            return self.num_timesteps < steps

    callback = EvaluateAndStop()
    start, start_cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps, callback=callback)
    wall, cpu = time.perf_counter() - start - callback.wall, time.process_time() - start_cpu - callback.cpu
    if model.num_timesteps != steps:
        raise RuntimeError(f"SB3 was meant to stop at {steps} steps but ran {model.num_timesteps}")
    return np.array(callback.records, dtype=float).reshape(-1, 2), cpu, wall


class _HasSteps(Protocol):
    steps_to_threshold: int | None


def steps_or_never(runs: list[_HasSteps]) -> np.ndarray:
    """Steps-to-threshold of each run, with ``inf`` for a run that never reached it (so it ranks above every
    finite count and ties with the other nevers)."""
    return np.array([np.inf if r.steps_to_threshold is None else r.steps_to_threshold for r in runs], float)


def quantile(values: np.ndarray, q: float) -> float:
    """The ``q``-quantile with linear interpolation between order statistics (numpy's default), where an
    interpolation that touches ``inf`` ("never") is ``inf``."""
    x = np.sort(np.asarray(values, dtype=float))
    position = q * (len(x) - 1)
    lo = int(np.floor(position))
    frac = position - lo
    if frac == 0.0:
        return float(x[lo])
    if not np.isfinite(x[lo + 1]):
        return float("inf")
    return float(x[lo] + frac * (x[lo + 1] - x[lo]))
