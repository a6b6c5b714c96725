"""REINFORCE (Williams 1992, "Simple statistical gradient-following algorithms for connectionist reinforcement
learning"): the policy-gradient theorem turned into a loss that autograd can differentiate.

The policy-gradient theorem (Sutton, McAllester, Singh & Mansour 2000) says that the gradient of the expected
return ``J(theta)`` is an expectation over the policy's own samples,

.. math:: \\nabla_\\theta J = \\mathbb E_{\\pi_\\theta}\\big[\\textstyle\\sum_t (G_t - b(s_t))
          \\nabla_\\theta \\log \\pi_\\theta(a_t | s_t)\\big],

for any baseline ``b`` that does not depend on the action (it leaves the mean unchanged and can shrink the
variance a great deal). :func:`reinforce_loss` is the function whose gradient is minus the sample estimate, so
that minimising it with any optimiser climbs ``J``. PPO (:mod:`course_lib.agents.ppo`) keeps this idea and
replaces ``G_t - b(s_t)`` by a GAE advantage and ``log pi`` by a clipped probability ratio.
"""

from __future__ import annotations

import torch


def reinforce_loss(
    log_probs: torch.Tensor, returns: torch.Tensor, baseline: torch.Tensor | float | None = None
) -> torch.Tensor:
    """The REINFORCE surrogate, to be minimised:

    .. math:: L(\\theta) = -\\frac{1}{N} \\sum_i \\big(G_i - b_i\\big) \\log \\pi_\\theta(a_i | s_i),
              \\qquad -\\nabla_\\theta L = \\frac1N \\sum_i (G_i - b_i)
              \\nabla_\\theta \\log \\pi_\\theta(a_i | s_i).

    The weights ``G_i - b_i`` are constants: no gradient flows into the returns or the baseline (a baseline
    that a value network computed is trained by its own loss).

    Args:
        log_probs: ``log pi_theta(a_i | s_i)`` of the sampled actions, any shape, with gradients.
        returns: ``G_i``, the return that followed each action, the shape of ``log_probs``.
        baseline: ``b_i``, a number or a tensor broadcastable to ``returns``; None (default) for no baseline.

    Returns:
        A scalar tensor (the mean over every sample).
    """
    if log_probs.shape != returns.shape:
        raise ValueError(
            f"log_probs and returns need one shape, got {tuple(log_probs.shape)} and {tuple(returns.shape)}"
        )
    weights = returns if baseline is None else returns - torch.as_tensor(baseline, dtype=returns.dtype)
    return -(weights.detach() * log_probs).mean()


__all__ = ["reinforce_loss"]
