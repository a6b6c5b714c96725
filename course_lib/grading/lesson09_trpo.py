"""Checks of lesson 09's TRPO pieces: conjugate gradient (the natural-gradient direction from Fisher-vector
products) and the line search's acceptance test; PPO's checks are in :mod:`course_lib.grading.lesson09`."""

from __future__ import annotations

import numpy as np
import torch

from course_lib.agents import trpo
from course_lib.grading.expect import CheckFailed, as_array, expect, expect_close, expect_finite, expect_no_mistake
from course_lib.grading.lesson09 import _tensor
from course_lib.grading.registry import exercise


def _cg_reference(a: torch.Tensor, b: torch.Tensor, iters: int, tol: float = 1e-10) -> torch.Tensor:
    """The library's conjugate gradient with the matrix-vector product ``a @ v`` (the exercise passes the
    matrix, as a check can send data but not a function; TRPO passes the Fisher-vector product instead)."""
    return trpo.conjugate_gradient(lambda v: a @ v, b, iters, tol)


def _cg_variant(a, b, iters, *, beta="right", alpha="right", residual=-1.0, direction="conjugate"):
    """Conjugate gradient with one step written wrongly, for diagnosing a learner's answer."""
    x, r = np.zeros_like(b), b.copy()
    p, rr = r.copy(), r @ r
    for _ in range(iters):
        if rr < 1e-10:
            break
        ap = a @ p
        step = rr / (p @ ap) if alpha == "right" else rr / (p @ p)
        x = x + step * p
        r = r + residual * step * ap
        new_rr = r @ r
        ratio = new_rr / rr if beta == "right" else rr / new_rr
        p = r.copy() if direction == "residual" else r + ratio * p
        rr = new_rr
    return x


def _spd(rng, n: int) -> np.ndarray:
    m = rng.normal(size=(n, n))
    return m @ m.T + 0.5 * np.eye(n)


@exercise("09.conjugate_gradient", points=2, reference=_cg_reference)
def conjugate_gradient(fn, rng):
    """``iters`` iterations of conjugate gradient on A x = b from x = 0, A used only through products."""
    cases = [(np.array([[4.0, 1.0], [1.0, 3.0]]), np.array([1.0, 2.0]), 2)]
    for n, iters in ((3, 1), (5, 2), (6, 6), (8, 3), (4, 10)):
        cases.append((_spd(rng, n), rng.normal(size=n), iters))
    for a, b, iters in cases:
        out = fn(_tensor(a), _tensor(b), iters)
        got = as_array(out, "x")
        if got.shape != b.shape:
            raise CheckFailed(f"return x with the shape of b, {b.shape}, got {got.shape}.")
        expect_finite(got, "x")
        want = _cg_reference(_tensor(a), _tensor(b), iters).numpy()
        expect_no_mistake(
            got,
            want,
            [
                (
                    np.linalg.solve(a, b),
                    "solved the system exactly (or ran more than `iters` iterations): stop after `iters` "
                    "iterations, each with one product A @ p.",
                ),
                (
                    _cg_variant(a, b, iters, direction="residual"),
                    "took the residual itself as the next direction (steepest descent); the next "
                    "direction is p = r_new + beta p with beta = (r_new^T r_new) / (r^T r).",
                ),
                (
                    _cg_variant(a, b, iters, beta="inverted"),
                    "inverted beta: beta = (r_new^T r_new) / (r_old^T r_old), the new residual's "
                    "squared norm on top.",
                ),
                (
                    _cg_variant(a, b, iters, alpha="p.p"),
                    "used p^T p in the step length; alpha = (r^T r) / (p^T A p).",
                ),
                (
                    _cg_variant(a, b, iters, residual=+1.0),
                    "added alpha A p to the residual; r_new = r - alpha A p (the residual is b - A x).",
                ),
            ],
            "x",
        )
        expect_close(
            got,
            want,
            "x",
            rtol=1e-6,
            atol=1e-8,
            hint="start from x = 0, r = p = b; each iteration: alpha = r^T r / p^T A p, x += alpha p, "
            "r -= alpha A p, p = r + (r_new^T r_new / r^T r) p.",
        )
    zero = fn(_tensor(np.eye(3) * 2.0), _tensor(np.zeros(3)), 5)
    got = as_array(zero, "x")
    expect(
        bool(np.all(np.isfinite(got))),
        "b = 0 gave NaN: the residual is already 0, so stop (before dividing) once r^T r < tol.",
    )
    expect_close(got, np.zeros(3), "x for b = 0", hint="x = 0 solves A x = 0.")


def _accept_cases(rng) -> list[tuple[tuple[float, float, float, float], bool, str]]:
    """(surrogate_new, surrogate_old, kl, max_kl), the right answer, and what the case is about."""
    bound = 0.01
    cases = [
        ((0.3, 0.1, 0.005, bound), True, "an improvement inside the bound"),
        ((0.3, 0.1, 0.02, bound), False, "a KL above the bound"),
        ((0.05, 0.1, 0.001, bound), False, "a surrogate that went down"),
        ((0.1, 0.1, 0.001, bound), False, "a surrogate that did not change"),
        ((0.3, 0.1, bound, bound), True, "a KL exactly on the bound"),
        ((float("inf"), 0.1, 0.001, bound), False, "a surrogate that is infinite"),
        ((float("nan"), 0.1, 0.001, bound), False, "a surrogate that is NaN"),
        ((0.3, 0.1, float("nan"), bound), False, "a KL that is NaN"),
        ((-0.2, -0.5, 0.014, 0.015), True, "an improvement of a negative surrogate"),
    ]
    for _ in range(6):
        old, kl = float(rng.normal()), float(rng.uniform(0.0, 0.03))
        new = old + float(rng.normal(scale=0.1))
        cases.append(((new, old, kl, bound), trpo.accept_step(new, old, kl, bound), "a random case"))
    return cases


_ACCEPT_HINTS = {
    "a KL above the bound": "accepted a step whose KL is above max_kl: the step must stay inside the trust "
    "region, kl <= max_kl.",
    "a surrogate that went down": "accepted a step that lowered the surrogate: it must improve, "
    "surrogate_new > surrogate_old.",
    "a surrogate that did not change": "accepted a step that left the surrogate unchanged: the test is a "
    "strict improvement, surrogate_new > surrogate_old.",
    "a KL exactly on the bound": "rejected a KL exactly on the bound: the constraint is kl <= max_kl, the "
    "bound itself is inside.",
    "a surrogate that is infinite": "accepted an infinite surrogate: a step whose surrogate or KL is not "
    "finite (math.isfinite) must fail.",
}


@exercise("09.accept_step", points=1, reference=trpo.accept_step)
def accept_step(fn, rng):
    """True exactly when the surrogate improved strictly and the KL stayed within the bound (finite
    values)."""
    for args, want, what in _accept_cases(rng):
        out = fn(*args)
        if not isinstance(out, (bool, np.bool_)):
            raise CheckFailed(f"return True or False (a bool), got {type(out).__name__}.")
        if bool(out) != want:
            raise CheckFailed(
                _ACCEPT_HINTS.get(
                    what,
                    f"the answer is wrong for {what} {args}: accept exactly when the surrogate improved and "
                    "the KL is within the bound.",
                )
            )
