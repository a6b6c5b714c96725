import numpy as np
import pytest
from grading_helpers import assert_diagnosed

from course_lib.agents import linear_sarsa, tile_coding


def _offset_mutant(offsets_of):
    def tile_indices(state, low, high, n_tilings, tiles_per_dim, table_size):
        scaled = (state - low) / (high - low) * tiles_per_dim
        offsets = offsets_of(np.arange(n_tilings)[:, None], np.arange(len(low))[None, :], n_tilings)
        coordinates = np.floor(scaled + offsets + np.zeros((n_tilings, len(low)))).astype(np.int64)
        return tile_coding.hash_tiles(coordinates, table_size)

    return tile_indices


tiles_without_offsets = _offset_mutant(lambda t, k, n: 0.0 * t)
tiles_diagonal_offsets = _offset_mutant(lambda t, k, n: t / n)
tiles_offsets_not_divided = _offset_mutant(lambda t, k, n: t * (2 * k + 1))


def tiles_not_scaled(state, low, high, n_tilings, tiles_per_dim, table_size):
    offsets = np.arange(n_tilings)[:, None] * (2 * np.arange(len(low)) + 1)[None, :] / n_tilings
    coordinates = np.floor((state - low) / (high - low) + offsets).astype(np.int64)
    return tile_coding.hash_tiles(coordinates, table_size)


def tiles_unhashed(state, low, high, n_tilings, tiles_per_dim, table_size):
    return tile_coding.tile_indices(state, low, high, n_tilings, tiles_per_dim, 2**40)


def phi_binary(indices, table_size):
    phi = np.zeros(table_size)
    phi[indices] = 1.0
    return phi


def sarsa_no_terminal_mask(w, phi, a, r, next_phi, next_a, terminated, alpha, gamma):
    delta = r + gamma * w[next_a] @ next_phi - w[a] @ phi
    w[a] += alpha * delta * phi
    return delta


def sarsa_uses_max(w, phi, a, r, next_phi, next_a, terminated, alpha, gamma):
    delta = r + (0.0 if terminated else gamma * np.max(w @ next_phi)) - w[a] @ phi
    w[a] += alpha * delta * phi
    return delta


def sarsa_updates_every_row(w, phi, a, r, next_phi, next_a, terminated, alpha, gamma):
    delta = r + (0.0 if terminated else gamma * w[next_a] @ next_phi) - w[a] @ phi
    w += alpha * delta * phi
    return delta


def sarsa_not_in_place(w, phi, a, r, next_phi, next_a, terminated, alpha, gamma):
    w = w.copy()
    return linear_sarsa.sarsa_update(w, phi, a, r, next_phi, next_a, terminated, alpha, gamma)


def sarsa_returns_nothing(w, phi, a, r, next_phi, next_a, terminated, alpha, gamma):
    linear_sarsa.sarsa_update(w, phi, a, r, next_phi, next_a, terminated, alpha, gamma)


def targets_max(next_values, terminated, cost=1.0):
    return np.max(cost + np.where(terminated, 0.0, next_values), axis=1)


def targets_no_terminal(next_values, terminated, cost=1.0):
    return np.min(cost + next_values, axis=1)


def targets_free_last_step(next_values, terminated, cost=1.0):
    return np.min(np.where(terminated, 0.0, cost + next_values), axis=1)


MUTANTS = {
    "02.tile_indices": [
        tiles_without_offsets,
        tiles_diagonal_offsets,
        tiles_offsets_not_divided,
        tiles_not_scaled,
        tiles_unhashed,
    ],
    "02.feature_vector": [phi_binary, lambda indices, table_size: indices.astype(float)],
    "02.sarsa_update": [
        sarsa_no_terminal_mask,
        sarsa_uses_max,
        sarsa_updates_every_row,
        sarsa_not_in_place,
        sarsa_returns_nothing,
    ],
    "02.bellman_targets": [targets_max, targets_no_terminal, targets_free_last_step],
}


@pytest.mark.parametrize(
    "exercise_id,mutant,phrase",
    [
        ("02.tile_indices", tiles_without_offsets, "same offset"),
        ("02.tile_indices", tiles_diagonal_offsets, "diagonal"),
        ("02.tile_indices", tiles_not_scaled, "tile units"),
        ("02.tile_indices", tiles_offsets_not_divided, "not divided"),
        ("02.feature_vector", phi_binary, "bincount"),
        ("02.sarsa_update", sarsa_uses_max, "Q-learning"),
        ("02.sarsa_update", sarsa_no_terminal_mask, "terminal"),
        ("02.sarsa_update", sarsa_updates_every_row, "only the row"),
        ("02.sarsa_update", sarsa_not_in_place, "in place"),
        ("02.bellman_targets", targets_max, "min_a"),
        ("02.bellman_targets", targets_no_terminal, "goal"),
    ],
)
def test_hints_diagnose(exercise_id, mutant, phrase):
    assert_diagnosed(exercise_id, mutant, phrase)
