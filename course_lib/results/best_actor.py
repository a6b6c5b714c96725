"""Keeping the best-evaluated actor of a run: the greedy evaluations a run already makes pick the actor it returns
(standard practice in deep RL; not the protocol of the humanoid control thesis, whose runs end with their last
actor)."""

from __future__ import annotations

import copy
import math

import numpy as np

from course_lib.training import evaluate


class BestActor:
    """A run's greedy evaluations and the actor that scored best in them. Called as ``on_eval(count)`` by
    :func:`course_lib.training.train`, it evaluates ``agent`` for ``episodes`` greedy episodes on ``env``
    (:func:`course_lib.training.evaluate`, seeded with the evaluation's index as ``train``'s own ``eval_env``
    is) and keeps a copy of the actor's weights whenever their mean return beats every earlier one (the first
    of equal ones). At the counts of ``measure_at`` it records ``measure(agent)`` of the current actor and of
    the best one so far, as ``measured[str(count)] = {"final": ..., "best": ...}``."""

    def __init__(self, agent, env, episodes: int, measure=None, measure_at: tuple[int, ...] = ()):
        self.agent, self.env, self.episodes = agent, env, episodes
        self.measure, self.measure_at = measure, tuple(measure_at)
        self.steps: list[int] = []
        self.returns: list[float] = []
        self.best_return, self.best_step, self.best_state = -math.inf, None, None
        self.measured: dict[str, dict] = {}

    def __call__(self, count: int) -> None:
        mean = float(np.mean(evaluate(self.agent, self.env, self.episodes, seed=len(self.steps))))
        self.steps.append(count)
        self.returns.append(mean)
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


__all__ = ["BestActor"]
