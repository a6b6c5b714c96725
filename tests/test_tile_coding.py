"""Tile coding (course_lib.agents.tile_coding): tile indices, hashing, feature vectors, the tilings figure."""

import numpy as np
import pytest

from course_lib.agents import tile_coding
from course_lib.envs import mountain_car

LOW, HIGH = mountain_car.LOW, mountain_car.HIGH


def test_same_state_same_tiles_and_batches_agree():
    rng = np.random.default_rng(0)
    states = rng.uniform(LOW, HIGH, size=(20, 2))
    batch = tile_coding.tile_indices(states, LOW, HIGH)
    assert batch.shape == (20, 8) and batch.dtype == np.int64
    for state, row in zip(states, batch):
        np.testing.assert_array_equal(tile_coding.tile_indices(state.copy(), LOW, HIGH), row)
        np.testing.assert_array_equal(tile_coding.tile_indices(state, LOW, HIGH), row)


def test_nearby_states_share_tiles_and_distant_ones_do_not():
    coder = tile_coding.TileCoder(LOW, HIGH, table_size=2**20)  # large table: no collisions to blur the count
    width = (HIGH - LOW) / 8
    rng = np.random.default_rng(1)
    for state in rng.uniform(LOW, HIGH, size=(50, 2)) * 0.9:
        near = state + np.array([width[0] / 64, 0.0])
        shared_near = np.intersect1d(coder(state), coder(near)).size
        assert shared_near >= 7  # moving 1/64 of a tile changes the tile of at most one of 8 tilings
        far = state + np.array([width[0], 0.0])  # one whole tile over: a different tile in every tiling
        assert np.intersect1d(coder(state), coder(far)).size == 0


def test_offsets_are_asymmetric():
    # tiling t is displaced by t (1, 3) / 8 tile widths: a move of 1/8 tile changes the tile of exactly one
    # tiling, and a different tiling for a move in position than for the same move in velocity (no diagonal
    # stacking)
    coder = tile_coding.TileCoder(LOW, HIGH, table_size=2**20)
    width = (HIGH - LOW) / 8
    state = LOW + width * np.array([3.01, 3.01])
    changed_x = np.flatnonzero(coder(state) != coder(state + [width[0] / 8, 0]))
    changed_v = np.flatnonzero(coder(state) != coder(state + [0, width[1] / 8]))
    np.testing.assert_array_equal(changed_x, [7])  # 0.01 + 7/8 + 1/8 crosses a tile boundary
    np.testing.assert_array_equal(changed_v, [5])  # 0.01 + (3 * 5 mod 8)/8 + 1/8 does


def test_hashing_stays_within_the_table():
    rng = np.random.default_rng(2)
    wide = rng.uniform(LOW - 5 * (HIGH - LOW), HIGH + 5 * (HIGH - LOW), size=(2000, 2))  # far outside the box
    for size in (1, 7, 4096):
        indices = tile_coding.tile_indices(wide, LOW, HIGH, table_size=size)
        assert indices.min() >= 0 and indices.max() < size
    coordinates = np.stack(np.meshgrid(np.arange(-20, 20), np.arange(-20, 20)), axis=-1).reshape(-1, 1, 2)
    hashed = tile_coding.hash_tiles(coordinates, 2**30)
    assert np.unique(hashed).size == coordinates.shape[0]  # distinct tiles, distinct entries in a large table
    with pytest.raises(ValueError, match="integer"):
        tile_coding.hash_tiles(coordinates.astype(float), 16)


def test_feature_vector_counts_active_tiles():
    phi = tile_coding.feature_vector(np.array([3, 0, 3, 9]), 10)
    np.testing.assert_array_equal(phi, [1, 0, 0, 2, 0, 0, 0, 0, 0, 1])
    coder = tile_coding.TileCoder(LOW, HIGH)
    assert coder.features(np.array([-0.5, 0.0])).sum() == 8
    with pytest.raises(ValueError, match="lie in"):
        tile_coding.feature_vector(np.array([10]), 10)


def test_tilings_figure_marks_the_active_tile_of_every_tiling():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from course_lib.plotting import tilings

    fig, ax = plt.subplots()
    point = np.array([1.4, 1.55])
    tilings(ax, tile_coding.tiling_offsets(8, 2), point)
    assert len(ax.patches) == 8
    for patch in ax.patches:
        x, y = patch.get_xy()
        assert x <= point[0] < x + 1 and y <= point[1] < y + 1
    plt.close(fig)
