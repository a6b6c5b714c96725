"""Small assertions for checks. Each raises :class:`CheckFailed` with a hint for the learner, never the answer."""

from __future__ import annotations

from typing import Any

import numpy as np


class CheckFailed(AssertionError):
    """A learner's answer is wrong; the message is the hint shown to them."""


def expect(condition: bool, hint: str) -> None:
    """Fail with ``hint`` unless ``condition`` holds."""
    if not condition:
        raise CheckFailed(hint)


def expect_type(value: Any, types: type | tuple[type, ...], what: str) -> None:
    """``value`` must be an instance of ``types``."""
    if not isinstance(value, types):
        names = " or ".join(t.__name__ for t in (types if isinstance(types, tuple) else (types,)))
        raise CheckFailed(f"{what} should be {names}, but your function returned {type(value).__name__}.")


def as_array(value: Any, what: str) -> np.ndarray:
    """``value`` as a float numpy array (accepts numbers, lists, numpy arrays and torch tensors)."""
    if hasattr(value, "detach") and hasattr(value, "numpy"):
        value = value.detach().cpu().numpy()
    if value is None:
        raise CheckFailed(f"{what} is None: did you forget a `return`?")
    if isinstance(value, (str, bytes)):
        raise CheckFailed(f"{what} should be a number or an array of numbers, got a string.")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise CheckFailed(f"{what} should be a number or an array of numbers, got {type(value).__name__}.") from None
    return array


def expect_shape(value: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    """``value`` converted to an array of exactly ``shape``; returns the array."""
    array = as_array(value, what)
    if array.shape != tuple(shape):
        raise CheckFailed(f"{what} should have shape {tuple(shape)}, got {array.shape}.")
    return array


def expect_finite(value: Any, what: str) -> np.ndarray:
    """``value`` converted to an array with no NaN or infinity; returns the array."""
    array = as_array(value, what)
    if not np.all(np.isfinite(array)):
        raise CheckFailed(f"{what} contains NaN or infinity.")
    return array


def expect_close(got: Any, want: Any, what: str, hint: str = "", rtol: float = 1e-5, atol: float = 1e-6) -> None:
    """``got`` must match ``want`` in shape and value (within rtol/atol). ``hint`` says what to look at."""
    want_array = np.asarray(want, dtype=float)
    got_array = expect_shape(got, want_array.shape, what)
    expect_finite(got_array, what)
    if not np.allclose(got_array, want_array, rtol=rtol, atol=atol):
        raise CheckFailed(f"{what} is not right on a test case." + (f" {hint}" if hint else ""))


def expect_equal(got: Any, want: Any, what: str, hint: str = "") -> None:
    """``got == want`` exactly (for integers, indices, booleans, tuples)."""
    if isinstance(want, np.ndarray) or isinstance(got, np.ndarray):
        same = np.shape(got) == np.shape(want) and bool(np.all(np.asarray(got) == want))
    else:
        same = got == want
    if not same:
        raise CheckFailed(f"{what} is not right on a test case." + (f" {hint}" if hint else ""))


def expect_no_mistake(got: Any, want: Any, mistakes: list[tuple[Any, str]], what: str) -> None:
    """Fail naming the first mistake whose answer ``got`` matches, among the ``(answer, hint)`` pairs that
    differ from the right answer ``want`` on this case ("``what`` is off: it looks like you ``hint``")."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    for value, hint in mistakes:
        value = np.asarray(value, dtype=float)
        if (
            value.shape == got.shape
            and np.allclose(got, value, rtol=1e-5, atol=1e-6)
            and not (value.shape == want.shape and np.allclose(value, want, rtol=1e-5, atol=1e-6))
        ):
            raise CheckFailed(f"{what} is off: it looks like you {hint}")


def expect_scalar_loss(loss: Any, what: str, *inputs: str) -> float:
    """``loss`` must be a one-number torch tensor that still depends on ``inputs`` (for backward());
    returns its value."""
    expect(
        hasattr(loss, "requires_grad") and hasattr(loss, "detach") and bool(loss.requires_grad),
        f"{what} must be a torch tensor that still depends on {' and '.join(inputs)} (no .item(), .detach() "
        "or numpy), or backward() cannot train the network.",
    )
    value = as_array(loss, what)
    expect(value.size == 1, f"{what} should be one number (a mean over the batch), got shape {value.shape}.")
    return float(expect_finite(value, what).reshape(()))
