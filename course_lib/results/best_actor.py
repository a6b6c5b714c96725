"""Keeping the best-evaluated actor of a run: the greedy evaluations a run already makes pick the actor it returns
(standard practice in deep RL; not the protocol of the humanoid control thesis, whose runs end with their last
actor)."""

from __future__ import annotations

import copy
import math

import numpy as np

from course_lib.training import evaluate


SELECT_SEED = 1000
"""The selection episodes of evaluation k start from seeds SELECT_SEED + n k, ... (n per evaluation)."""


class BestActor:
    """A run's greedy evaluations and the actor that scored best in them. Called as ``on_eval(count)`` by
    :func:`course_lib.training.train`, it evaluates ``agent`` for ``episodes`` greedy episodes on ``env``
    (:func:`course_lib.training.evaluate`, seeded with the evaluation's index as ``train``'s own ``eval_env``
    is: ``returns``) and keeps a copy of the actor's weights whenever their mean return beats every earlier
    one (the first of equal ones). With ``select_env``, an environment of n copies, the actor kept is instead
    the best on n more episodes, seeded from :data:`SELECT_SEED` (``select_returns``), so that the recorded
    evaluations stay those of every other run. At the counts of ``measure_at`` it records ``measure(agent)``
    of the current actor and of the best one so far, as ``measured[str(count)] = {"final": ..., "best":
    ...}``."""

    def __init__(self, agent, env, episodes: int, measure=None, measure_at: tuple[int, ...] = (), select_env=None):
        self.agent, self.env, self.episodes = agent, env, episodes
        self.measure, self.measure_at, self.select_env = measure, tuple(measure_at), select_env
        self.steps: list[int] = []
        self.returns: list[float] = []
        self.select_returns: list[float] = []
        self.best_return, self.best_step, self.best_state = -math.inf, None, None
        self.measured: dict[str, dict] = {}

    def __call__(self, count: int) -> None:
        mean = float(np.mean(evaluate(self.agent, self.env, self.episodes, seed=len(self.steps))))
        self.steps.append(count)
        self.returns.append(mean)
        if self.select_env is not None:
            n = self.select_env.num_envs
            seed = SELECT_SEED + n * len(self.select_returns)
            mean = float(np.mean(evaluate(self.agent, self.select_env, n, seed=seed)))
            self.select_returns.append(mean)
        if mean > self.best_return:
            self.best_return, self.best_step = mean, count
            self.best_state = copy.deepcopy(self.agent.actor.state_dict())
        if count in self.measure_at:
            self.measured[str(count)] = {"final": self.measure(self.agent), "best": self.with_best(self.measure)}

    def with_best(self, measure):
        """``measure(agent)`` with the best actor's weights in the agent, its own put back afterwards."""
        current = copy.deepcopy(self.agent.actor.state_dict())
        self.agent.actor.load_state_dict(self.best_state)
        try:
            return measure(self.agent)
        finally:
            self.agent.actor.load_state_dict(current)


__all__ = ["SELECT_SEED", "BestActor"]
