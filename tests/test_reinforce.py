"""REINFORCE's loss: its gradient is the score-function estimate; a baseline keeps the mean and cuts the
variance."""

import numpy as np
import pytest
import torch

from course_lib.agents.ppo import gaussian_log_prob
from course_lib.agents.reinforce import reinforce_loss


def test_gradient_is_the_score_function_estimate_and_weights_carry_no_gradient():
    mu, log_std = torch.tensor([0.3], requires_grad=True), torch.tensor([-0.2])
    actions = torch.tensor([[0.1], [1.2], [-0.4], [0.8]])
    returns = torch.tensor([1.0, 3.0, -2.0, 0.5], requires_grad=True)
    baseline = torch.tensor(0.7, requires_grad=True)
    loss = reinforce_loss(gaussian_log_prob(mu.expand(4, 1), log_std, actions), returns, baseline)
    loss.backward()
    score = (actions[:, 0] - 0.3) / np.exp(-0.2) ** 2  # d/dmu log N(a; mu, sigma^2) = (a - mu) / sigma^2
    want = -((returns.detach() - 0.7) * score).mean()
    assert mu.grad.item() == pytest.approx(want.item(), rel=1e-5)
    assert returns.grad is None and baseline.grad is None
    plain = reinforce_loss(torch.zeros(4), torch.ones(4))
    assert plain.item() == 0.0
    with pytest.raises(ValueError, match="one shape"):
        reinforce_loss(torch.zeros(3), torch.zeros(4))


def test_a_baseline_keeps_the_mean_and_shrinks_the_variance():
    rng = np.random.default_rng(0)
    mu, sigma, offset = 0.0, 1.0, 20.0
    estimates = {None: [], offset: []}
    for _ in range(1500):
        a = rng.normal(mu, sigma, size=8)
        rewards = offset - (a - 1.0) ** 2  # true gradient of E[r] at mu = 0: -2 (mu - 1) = 2
        for b, found in estimates.items():
            m = torch.tensor([mu], requires_grad=True)
            logp = gaussian_log_prob(m.expand(8, 1), torch.zeros(1), torch.as_tensor(a[:, None]).float())
            reinforce_loss(logp, torch.as_tensor(rewards).float(), b).backward()
            found.append(-m.grad.item())
    plain, based = np.array(estimates[None]), np.array(estimates[offset])
    for g in (plain, based):
        assert abs(g.mean() - 2.0) < 4 * g.std() / np.sqrt(len(g))
    assert based.var() < plain.var() / 4  # about 8 times smaller here
