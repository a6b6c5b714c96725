"""Checks of lesson 02 (function approximation): tile indices, feature vector, linear Sarsa, FVI targets."""

from __future__ import annotations

import numpy as np

from course_lib.agents import fitted_vi, linear_sarsa, tile_coding
from course_lib.envs import mountain_car
from course_lib.grading.expect import CheckFailed, as_array, expect, expect_close, expect_shape
from course_lib.grading.registry import exercise


def _tile_cases(rng):
    """(state, low, high, n_tilings, tiles_per_dim, table_size): fixed Mountain Car cases, random boxes."""
    low, high = mountain_car.LOW, mountain_car.HIGH
    cases = [
        (np.array([-0.5, 0.0]), low, high, 8, 8, 4096),
        (np.array([0.3, -0.05]), low, high, 8, 8, 4096),
        (np.array([-1.2, -0.07]), low, high, 4, 5, 512),
    ]
    for _ in range(15):
        dims = int(rng.integers(1, 4))
        box_low = rng.uniform(-3, 0, size=dims)
        box_high = box_low + rng.uniform(0.5, 4, size=dims)
        state = rng.uniform(box_low, box_high)
        cases.append(
            (
                state,
                box_low,
                box_high,
                int(rng.integers(2, 9)),
                int(rng.integers(2, 11)),
                int(rng.choice([64, 1000, 4096])),
            )
        )
    return cases


def _hashed(state, low, high, n_tilings, tiles_per_dim, table_size, offsets):
    scaled = (state - low) / (high - low) * tiles_per_dim
    return tile_coding.hash_tiles(np.floor(scaled + offsets).astype(np.int64), table_size)


@exercise("02.tile_indices", points=3, reference=tile_coding.tile_indices)
def tile_indices(fn, rng):
    """One hashed entry per tiling: floor(tiles_per_dim (s - low)/(high - low) + t (2k + 1)/n_tilings)."""
    generic = (
        "Check the scaling to tile units, the offsets t (2k + 1) / n_tilings, np.floor, the cast to integers "
        "and the order of the coordinates (one row per tiling, one column per dimension) for hash_tiles."
    )
    first_failure = None
    for state, low, high, n_tilings, tiles, size in _tile_cases(rng):
        got = fn(state.copy(), low.copy(), high.copy(), n_tilings, tiles, size)
        got = expect_shape(got, (n_tilings,), f"the indices of a state with {n_tilings} tilings")
        expect(np.all(got == np.round(got)), "tile indices must be integers (entries of the weight table).")
        expect(
            np.all((got >= 0) & (got < size)),
            f"indices must lie in [0, table_size) = [0, {size}): hash "
            "the coordinates with hash_tiles(coordinates, table_size).",
        )
        want = tile_coding.tile_indices(state, low, high, n_tilings, tiles, size)
        if np.array_equal(got, want):
            continue
        t = np.arange(n_tilings)[:, None]
        k = np.arange(low.size)[None, :]
        case = (state, low, high, n_tilings, tiles, size)
        mistakes = {
            "every tiling has the same offset: tiling t must be shifted by t (2k + 1) / n_tilings tile "
            "widths.": _hashed(*case, np.zeros((n_tilings, low.size))),
            "the offsets are the same in every dimension (t / n_tilings): use t (2k + 1) / n_tilings in "
            "dimension k, so that the tilings are not stacked along the diagonal.": _hashed(
                *case, np.broadcast_to(t / n_tilings, (n_tilings, low.size))
            ),
            "the offsets are not divided by n_tilings: a shift is a fraction t (2k + 1) / n_tilings of a "
            "tile.": _hashed(*case, t * (2.0 * k + 1)),
            "the state is not scaled to tile units: use tiles_per_dim (s - low) / (high - low) before adding "
            "the offsets.": _hashed(state, low, high, n_tilings, 1, size, t * (2 * k + 1) / n_tilings),
        }
        matching = [hint for hint, value in mistakes.items() if np.array_equal(got, value)]
        if len(matching) == 1:  # a diagnosis only when exactly one typical mistake explains this case
            raise CheckFailed(f"your indices are off: it looks like {matching[0]}")
        first_failure = first_failure or generic
    if first_failure:
        raise CheckFailed(f"the tile indices are not right on a test case. {first_failure}")


@exercise("02.feature_vector", points=1, reference=tile_coding.feature_vector)
def feature_vector(fn, rng):
    """phi_j = the number of tilings whose active tile is entry j of the table (a float vector)."""
    cases = [(np.array([3, 0, 7]), 8), (np.array([5, 2, 5, 9]), 12)]  # the second has a hash collision
    for _ in range(10):
        size = int(rng.integers(10, 300))
        cases.append((rng.choice(size, size=int(rng.integers(1, 9)), replace=False), size))
    for indices, size in cases:
        got = fn(indices.copy(), size)
        got = expect_shape(got, (size,), f"phi for a table of {size} entries")
        want = tile_coding.feature_vector(indices, size)
        if len(set(indices.tolist())) < len(indices) and np.array_equal(got, np.minimum(want, 1)):
            raise CheckFailed(
                "when two tilings hash to the same entry, that entry's feature is 2: q = w . phi must "
                "equal the sum of the active weights (np.bincount counts repeats; phi[idx] = 1 "
                "does not)."
            )
        expect_close(got, want, "phi", hint="phi has a 1 at each active index and 0 elsewhere.")


def _sarsa_cases(rng):
    w = np.array([[0.0, 1.0, 2.0, 0.0], [1.0, 0.0, 0.0, 3.0]])
    phi, next_phi = np.array([1.0, 1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0, 1.0])
    cases = [(w, phi, 0, -1.0, next_phi, 1, False, 0.1, 1.0), (w, phi, 0, -1.0, next_phi, 1, True, 0.1, 1.0)]
    for _ in range(12):
        n_actions, n_features = int(rng.integers(2, 5)), int(rng.integers(5, 40))
        phi = (rng.random(n_features) < 0.3).astype(float)
        next_phi = (rng.random(n_features) < 0.3).astype(float)
        cases.append(
            (
                rng.normal(size=(n_actions, n_features)),
                phi,
                int(rng.integers(n_actions)),
                float(rng.normal()),
                next_phi,
                int(rng.integers(n_actions)),
                bool(rng.random() < 0.3),
                float(rng.uniform(0.01, 0.5)),
                float(rng.uniform(0.5, 1.0)),
            )
        )
    return cases


@exercise("02.sarsa_update", points=3, reference=linear_sarsa.sarsa_update)
def sarsa_update(fn, rng):
    """In place: w_a += alpha (r + gamma w_a' . phi' (1 - terminated) - w_a . phi) phi; return delta."""
    for w, phi, a, r, next_phi, next_a, done, alpha, gamma in _sarsa_cases(rng):
        got_w, want_w = w.copy(), w.copy()
        delta = fn(got_w, phi.copy(), a, r, next_phi.copy(), next_a, done, alpha, gamma)
        want_delta = linear_sarsa.sarsa_update(want_w, phi, a, r, next_phi, next_a, done, alpha, gamma)
        expect(
            not np.array_equal(got_w, w) or np.array_equal(want_w, w),
            "w was not changed: update the weights in place (w[action] += ...), do not build a new array.",
        )
        others = np.arange(len(w)) != a
        expect(
            np.allclose(got_w[others], w[others]),
            "only the row w[action] of the action taken may change: the "
            "gradient of w_a . phi(s) is zero for the other actions.",
        )
        if not np.allclose(got_w, want_w):
            q_target = r + (0.0 if done else gamma * np.max(w @ next_phi)) - w[a] @ phi
            if (
                not done
                and np.allclose(got_w[a], w[a] + alpha * q_target * phi)
                and not np.isclose(q_target, want_delta)
            ):
                raise CheckFailed(
                    "you bootstrapped from max_b q(s', b) (that is Q-learning): Sarsa uses "
                    "q(s', a') of the next action actually taken."
                )
            if done:
                raise CheckFailed(
                    "on a terminal transition there is nothing to bootstrap from: the target is r."
                )
        expect_close(
            got_w,
            want_w,
            "w after the update",
            hint="Compare your TD error with r + gamma w[a'] . phi' - w[a] . phi.",
        )
        expect(delta is not None, "return the TD error delta (a float) as well as updating w.")
        expect_close(as_array(delta, "the returned delta"), want_delta, "the returned TD error delta")


@exercise("02.bellman_targets", points=2, reference=fitted_vi.bellman_targets)
def bellman_targets(fn, rng):
    """y_i = min_a [cost + (1 - terminated_ia) J(s'_ia)]: fitted value iteration targets of a cost-to-go."""
    cases = [
        (np.array([[5.0, 3.0, 4.0], [10.0, 2.0, 1.0]]), np.array([[False] * 3, [False, False, True]]), 1.0)
    ]
    for _ in range(10):
        n, n_actions = int(rng.integers(1, 20)), int(rng.integers(2, 5))
        cases.append(
            (
                rng.uniform(0, 50, size=(n, n_actions)),
                rng.random((n, n_actions)) < 0.2,
                float(rng.choice([1.0, 2.0, 0.5])),
            )
        )
    for next_values, terminated, cost in cases:
        got = fn(next_values.copy(), terminated.copy(), cost)
        got = expect_shape(got, (len(next_values),), "the targets (one per sample state)")
        want = fitted_vi.bellman_targets(next_values, terminated, cost)
        if np.allclose(got, want):
            continue
        continued = cost + np.where(terminated, 0.0, next_values)
        if np.allclose(got, continued.max(axis=1)):
            raise CheckFailed(
                "you took the max over actions: J is a cost to go (steps to the goal), so the best "
                "action is the one with the smallest cost, min_a."
            )
        if np.allclose(got, (cost + next_values).min(axis=1)):
            raise CheckFailed(
                "a move that reaches the goal must not add J(s'): the cost to go from the goal is 0."
            )
        if np.allclose(got, np.where(terminated, 0.0, cost + next_values).min(axis=1)):
            raise CheckFailed(
                "the step that reaches the goal still costs `cost`: only the J(s') term is dropped."
            )
        expect_close(got, want, "the targets", hint="y_i = min over a of [cost + (1 - terminated) J(s').]")
