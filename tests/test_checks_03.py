import pytest
from grading_helpers import assert_diagnosed

from course_lib.agents import off_policy_td


def ratio_upside_down(target_probs, behaviour_probs, action):
    return behaviour_probs[action] / target_probs[action]


def td_without_rho(w, x, x_next, reward, rho, alpha, gamma):
    return w + alpha * (reward + gamma * w @ x_next - w @ x) * x


def td_residual_gradient(w, x, x_next, reward, rho, alpha, gamma):
    return w + alpha * rho * (reward + gamma * w @ x_next - w @ x) * (x - gamma * x_next)


def td_in_place_returns_none(w, x, x_next, reward, rho, alpha, gamma):
    w += alpha * rho * (reward + gamma * w @ x_next - w @ x) * x


def dp_without_mean(w, features, p, rewards, gamma, alpha):
    values = features @ w
    return w + alpha * features.T @ (rewards + gamma * p @ values - values)


def dp_transposed(w, features, p, rewards, gamma, alpha):
    values = features @ w
    return w + alpha / len(p) * features.T @ (rewards + gamma * p.T @ values - values)


def dp_without_reward(w, features, p, rewards, gamma, alpha):
    values = features @ w
    return w + alpha / len(p) * features.T @ (gamma * p @ values - values)


def tdc_without_correction(w, v, x, x_next, reward, rho, alpha, beta, gamma):
    _, new_v = off_policy_td.tdc_update(w, v, x, x_next, reward, rho, alpha, beta, gamma)
    return off_policy_td.td_update(w, x, x_next, reward, rho, alpha, gamma), new_v


def tdc_correction_with_x(w, v, x, x_next, reward, rho, alpha, beta, gamma):
    delta = reward + gamma * w @ x_next - w @ x
    return w + alpha * rho * (delta * x - gamma * x * (x @ v)), v + beta * rho * (delta - v @ x) * x


def tdc_v_without_rho(w, v, x, x_next, reward, rho, alpha, beta, gamma):
    delta = reward + gamma * w @ x_next - w @ x
    return w + alpha * rho * (delta * x - gamma * x_next * (x @ v)), v + beta * (delta - v @ x) * x


def tdc_uses_new_v(w, v, x, x_next, reward, rho, alpha, beta, gamma):
    delta = reward + gamma * w @ x_next - w @ x
    v = v + beta * rho * (delta - v @ x) * x
    return w + alpha * rho * (delta * x - gamma * x_next * (x @ v)), v


MUTANTS = {
    "03.importance_ratio": [
        ratio_upside_down,
        lambda target_probs, behaviour_probs, action: target_probs[action],
    ],
    "03.td_update": [td_without_rho, td_residual_gradient, td_in_place_returns_none],
    "03.expected_dp_update": [dp_without_mean, dp_transposed, dp_without_reward],
    "03.tdc_update": [tdc_without_correction, tdc_correction_with_x, tdc_v_without_rho, tdc_uses_new_v],
}


@pytest.mark.parametrize(
    "exercise_id,mutant,phrase",
    [
        ("03.importance_ratio", ratio_upside_down, "upside down"),
        ("03.td_update", td_without_rho, "rho"),
        ("03.td_update", td_residual_gradient, "residual-gradient"),
        ("03.td_update", td_in_place_returns_none, "None"),
        ("03.expected_dp_update", dp_without_mean, "|S|"),
        ("03.expected_dp_update", dp_transposed, "transposed"),
        ("03.tdc_update", tdc_without_correction, "gradient correction"),
        ("03.tdc_update", tdc_correction_with_x, "instead of x'"),
        ("03.tdc_update", tdc_v_without_rho, "update of v"),
        ("03.tdc_update", tdc_uses_new_v, "old v"),
    ],
)
def test_hints_diagnose(exercise_id, mutant, phrase):
    assert_diagnosed(exercise_id, mutant, phrase)
