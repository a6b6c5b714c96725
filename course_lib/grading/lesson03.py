"""Checks of lesson 03 (Baird's counterexample): importance ratio, off-policy TD, expected DP, TDC."""

from __future__ import annotations

import numpy as np

from course_lib.agents import off_policy_td
from course_lib.envs.baird import BairdCounterexample
from course_lib.grading.expect import CheckFailed, as_array, expect, expect_close, expect_shape
from course_lib.grading.registry import exercise


@exercise("03.importance_ratio", points=1, reference=off_policy_td.importance_ratio)
def importance_ratio(fn, rng):
    """rho = pi(a given s) / b(a given s) for the action the behaviour policy took."""
    baird = BairdCounterexample()
    cases = [
        (baird.target_policy[0], baird.behaviour_policy[0], 1),
        (baird.target_policy[0], baird.behaviour_policy[0], 0),
    ]
    for _ in range(10):
        n_actions = int(rng.integers(2, 6))
        target, behaviour = rng.dirichlet(np.ones(n_actions)), rng.dirichlet(np.ones(n_actions))
        cases.append((target, behaviour, int(rng.integers(n_actions))))
    for target, behaviour, action in cases:
        got = as_array(fn(target.copy(), behaviour.copy(), action), "rho")
        want = target[action] / behaviour[action]
        expect(got.shape == (), f"rho should be one number, got an array of shape {got.shape}.")
        inverted = behaviour[action] / target[action] if target[action] > 0 else np.inf
        if np.isclose(got, inverted) and not np.isclose(got, want):
            raise CheckFailed("the ratio is upside down: rho = pi(a|s) / b(a|s), target over behaviour.")
        expect_close(
            got,
            want,
            "rho",
            hint="rho re-weights a sample drawn from b as if it came from pi: "
            "pi(a|s) / b(a|s) for the action taken.",
        )


def _transition_cases(rng):
    """(w, x, x_next, reward, rho, alpha, gamma): two from Baird's problem, then random ones."""
    baird = BairdCounterexample()
    w0 = np.array([1, 1, 1, 1, 1, 1, 10, 1], dtype=float)
    cases = [
        (w0, baird.features[2], baird.features[6], 0.0, 7.0, 0.01, 0.99),
        (w0, baird.features[6], baird.features[6], 0.0, 7.0, 0.01, 0.99),
    ]
    for _ in range(12):
        d = int(rng.integers(2, 10))
        cases.append(
            (
                rng.normal(size=d),
                rng.normal(size=d),
                rng.normal(size=d),
                float(rng.normal()),
                float(rng.choice([0.0, 0.5, 1.0, 7.0, rng.uniform(0, 3)])),
                float(rng.uniform(0.001, 0.5)),
                float(rng.uniform(0.5, 1.0)),
            )
        )
    return cases


@exercise("03.td_update", points=2, reference=off_policy_td.td_update)
def td_update(fn, rng):
    """New w = w + alpha rho (r + gamma w . x' - w . x) x (off-policy semi-gradient TD(0))."""
    for w, x, x_next, r, rho, alpha, gamma in _transition_cases(rng):
        got = fn(w.copy(), x.copy(), x_next.copy(), r, rho, alpha, gamma)
        if got is None:
            raise CheckFailed("return the new weight vector (your function returned None).")
        got = expect_shape(got, w.shape, "the new w")
        want = off_policy_td.td_update(w, x, x_next, r, rho, alpha, gamma)
        if np.allclose(got, want):
            continue
        delta = r + gamma * w @ x_next - w @ x
        mistakes = {
            "forgot the importance ratio rho": w + alpha * delta * x,
            "used the full gradient of the squared TD error, (x - gamma x'), instead of the semi-gradient x "
            "(that is the residual-gradient algorithm)": w + alpha * rho * delta * (x - gamma * x_next),
            "forgot the discount gamma": w + alpha * rho * (r + w @ x_next - w @ x) * x,
            "moved along x(S') instead of x(S)": w + alpha * rho * delta * x_next,
        }
        for hint, value in mistakes.items():
            if np.allclose(got, value):
                raise CheckFailed(f"the new w is off: it looks like you {hint}.")
        expect_close(got, want, "the new w", hint="w + alpha rho delta x, with delta = r + gamma w.x' - w.x.")


@exercise("03.expected_dp_update", points=2, reference=off_policy_td.expected_dp_update)
def expected_dp_update(fn, rng):
    """New w = w + (alpha / |S|) X^T (r_pi + gamma P_pi X w - X w) (one sweep of semi-gradient DP)."""
    baird = BairdCounterexample()
    p_pi = baird.policy_transition_matrix(baird.target_policy)
    cases = [
        (np.array([1, 1, 1, 1, 1, 1, 10, 1], dtype=float), baird.features, p_pi, np.zeros(7), 0.99, 0.01)
    ]
    for _ in range(10):
        n_states, d = int(rng.integers(2, 8)), int(rng.integers(2, 9))
        p = rng.dirichlet(np.ones(n_states), size=n_states)
        cases.append(
            (
                rng.normal(size=d),
                rng.normal(size=(n_states, d)),
                p,
                rng.normal(size=n_states),
                float(rng.uniform(0.5, 1.0)),
                float(rng.uniform(0.01, 0.5)),
            )
        )
    for w, features, p, rewards, gamma, alpha in cases:
        got = fn(w.copy(), features.copy(), p.copy(), rewards.copy(), gamma, alpha)
        if got is None:
            raise CheckFailed("return the new weight vector (your function returned None).")
        got = expect_shape(got, w.shape, "the new w")
        want = off_policy_td.expected_dp_update(w, features, p, rewards, gamma, alpha)
        if np.allclose(got, want):
            continue
        values = features @ w
        error = rewards + gamma * p @ values - values
        mistakes = {
            "forgot to divide by the number of states |S|": w + alpha * features.T @ error,
            "used P_pi transposed: row s of P_pi holds the probabilities of the successors of s": w
            + alpha / len(p) * features.T @ (rewards + gamma * p.T @ values - values),
            "left out the expected reward r_pi": w
            + alpha / len(p) * features.T @ (gamma * p @ values - values),
        }
        for hint, value in mistakes.items():
            if not np.allclose(value, want) and np.allclose(got, value):
                raise CheckFailed(f"the new w is off: it looks like you {hint}.")
        expect_close(
            got,
            want,
            "the new w",
            hint="sum over states s of (expected target - v(s)) x(s), times "
            "alpha / |S|; in matrix form X^T (r + gamma P X w - X w).",
        )


@exercise("03.tdc_update", points=3, reference=off_policy_td.tdc_update)
def tdc_update(fn, rng):
    """TDC: w += alpha rho (delta x - gamma x' (x . v)), v += beta rho (delta - v . x) x; return (w, v)."""
    for w, x, x_next, r, rho, alpha, gamma in _transition_cases(rng):
        v = rng.normal(size=w.shape) * 0.5
        beta = float(rng.uniform(0.01, 0.5))
        got = fn(w.copy(), v.copy(), x.copy(), x_next.copy(), r, rho, alpha, beta, gamma)
        if not (isinstance(got, tuple) and len(got) == 2):
            raise CheckFailed("return a pair (new_w, new_v).")
        got_w = expect_shape(got[0], w.shape, "the new w")
        got_v = expect_shape(got[1], v.shape, "the new v")
        want_w, want_v = off_policy_td.tdc_update(w, v, x, x_next, r, rho, alpha, beta, gamma)
        delta = r + gamma * w @ x_next - w @ x
        if not np.allclose(got_w, want_w):
            mistakes = {
                "left out the gradient correction -gamma x' (x . v) (that is plain semi-gradient TD)": w
                + alpha * rho * delta * x,
                "used x instead of x' in the correction term": w
                + alpha * rho * (delta * x - gamma * x * (x @ v)),
                "forgot rho in the update of w": w + alpha * (delta * x - gamma * x_next * (x @ v)),
                "used the new v in the update of w: both updates use the old v": w
                + alpha * rho * (delta * x - gamma * x_next * (x @ want_v)),
            }
            for hint, value in mistakes.items():
                if not np.allclose(value, want_w) and np.allclose(got_w, value):
                    raise CheckFailed(f"the new w is off: it looks like you {hint}.")
            expect_close(got_w, want_w, "the new w", hint="w + alpha rho (delta x - gamma x' (x . v)).")
        if not np.allclose(got_v, want_v):
            if not np.isclose(rho, 1.0) and np.allclose(got_v, v + beta * (delta - v @ x) * x):
                raise CheckFailed("the new v is off: it looks like you forgot rho in the update of v.")
            expect_close(
                got_v,
                want_v,
                "the new v",
                hint="v + beta rho (delta - v . x) x: v tracks the regression of rho delta on x.",
            )
