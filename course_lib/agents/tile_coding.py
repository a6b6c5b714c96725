"""Tile coding: sparse binary features from overlapping, offset grids.

After Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), section 9.5.4.
Each of n tilings is a grid over the box [low, high], with m tiles per dimension.
Tiling t is displaced by t (2k + 1) / n of a tile in dimension k (the asymmetric offsets 1, 3, 5, ...).
With u_k = m (s_k - low_k) / (high_k - low_k) the state in tile units, its tile in tiling t is

    c[t, k] = floor(u_k + t (2k + 1) / n)

The key (t, c[t, 1], ..., c[t, d]) of each active tile is hashed into a table of fixed size.
The feature vector phi(s) is 1 at the n active entries and 0 elsewhere.
So q(s, a, w) = w_a . phi(s) is the sum of n weights, and grad_w q(s, a, w) = phi(s).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

_HASH_MULTIPLIER = np.uint64(1_000_003)
_MIX_CONSTANT = np.uint64(0xFF51AFD7ED558CCD)
_SHIFT = np.uint64(33)


def hash_tiles(coordinates: np.ndarray, table_size: int) -> np.ndarray:
    """Hash the integer tile coordinates of every tiling into a table of ``table_size`` entries.

    Row t of ``coordinates`` holds the integer grid coordinates of the active tile of tiling t.
    The key of that tile is the sequence (t, c_1, ..., c_d).
    It is folded into one 64-bit integer (polynomial hash), mixed (the finaliser of MurmurHash3) and reduced
    modulo ``table_size``.
    The hash is deterministic: the same tile always lands in the same entry.
    Different tiles collide only rarely when the table is large enough.

    Args:
        coordinates: integer array of shape (..., n_tilings, d).
        table_size: number of entries in the weight table (> 0).

    Returns:
        int64 array of shape (..., n_tilings) with values in [0, table_size).
    """
    coordinates = np.asarray(coordinates)
    if coordinates.ndim < 2 or coordinates.dtype.kind not in "iu":
        raise ValueError(
            f"coordinates must be an integer array of shape (..., n_tilings, d), got "
            f"dtype {coordinates.dtype} and shape {coordinates.shape}"
        )
    if not (isinstance(table_size, (int, np.integer)) and table_size > 0):
        raise ValueError(f"table_size must be a positive integer, got {table_size!r}")
    key = np.arange(coordinates.shape[-2], dtype=np.uint64)
    for k in range(coordinates.shape[-1]):
        key = key * _HASH_MULTIPLIER + coordinates[..., k].astype(np.uint64)
    key ^= key >> _SHIFT
    key *= _MIX_CONSTANT
    key ^= key >> _SHIFT
    return (key % np.uint64(table_size)).astype(np.int64)


@functools.lru_cache(maxsize=32)
def tiling_offsets(n_tilings: int, dims: int) -> np.ndarray:
    """Each tiling's displacement offsets[t, k] = t (2k + 1) / n_tilings tile widths, (n_tilings, dims).

    Read-only and cached (it is needed at every step).
    """
    offsets = np.arange(n_tilings)[:, None] * (2 * np.arange(dims) + 1)[None, :] / n_tilings
    offsets.setflags(write=False)
    return offsets


def tile_indices(
    state: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    n_tilings: int = 8,
    tiles_per_dim: int = 8,
    table_size: int = 4096,
) -> np.ndarray:
    """The table entries of the tiles that contain ``state``, one per tiling.

    Each tiling is a grid of tiles 1/``tiles_per_dim`` of the range [low, high] wide in every dimension.
    Tiling t is displaced by t/n_tilings of a tile width times (1, 3, 5, ...), the asymmetric offsets
    recommended by Sutton & Barto, section 9.5.4.
    In tile-width units, with u = tiles_per_dim (s - low) / (high - low)::

        c[t, k] = floor(u_k + t (2k + 1) / n_tilings)          index[t] = hash_tiles(c, table_size)[t]

    Args:
        state: array of shape (d,) (one state) or (N, d) (a batch of states).
        low, high: arrays of shape (d,), the ends of the range that ``tiles_per_dim`` tiles span.
        n_tilings: number of tilings (8 in Sutton & Barto's Mountain Car experiments).
        tiles_per_dim: tiles per dimension in each tiling (8 there: each tile covers 1/8 of the range).
        table_size: size of the hashed weight table.

    Returns:
        int64 array of shape (n_tilings,) (or (N, n_tilings)), values in [0, table_size).
    """
    state = np.asarray(state, dtype=float)
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    if low.shape != high.shape or low.ndim != 1 or state.shape[-1:] != low.shape or not (high > low).all():
        raise ValueError(
            f"state must have shape (d,) or (N, d) with low < high of shape (d,); got state "
            f"{state.shape}, low {low.shape}, high {high.shape}"
        )
    if n_tilings < 1 or tiles_per_dim < 1:
        raise ValueError(f"n_tilings and tiles_per_dim must be >= 1, got {n_tilings} and {tiles_per_dim}")
    scaled = (state - low) / (high - low) * tiles_per_dim
    coordinates = np.floor(scaled[..., None, :] + tiling_offsets(n_tilings, low.size)).astype(np.int64)
    return hash_tiles(coordinates, table_size)


def feature_vector(indices: np.ndarray, table_size: int) -> np.ndarray:
    """The binary feature vector phi(s) of a tile-coded state, from its active table entries.

    phi_j(s) = number of tilings whose active tile is stored in entry j: 1 for an active tile, 0 elsewhere,
    and 2 (or more) in the rare entry that two tilings hash to.
    With this convention q(s, a) = w_a . phi(s) equals the sum of the active weights, and phi(s) is exactly
    its gradient.

    Args:
        indices: int array of shape (n_tilings,), values in [0, table_size).
        table_size: length of the feature vector.

    Returns:
        float array of shape (table_size,).
    """
    indices = np.asarray(indices)
    if indices.ndim != 1 or not np.issubdtype(indices.dtype, np.integer):
        raise ValueError(
            f"indices must be a 1-D integer array, got dtype {indices.dtype} shape {indices.shape}"
        )
    if indices.size and (indices.min() < 0 or indices.max() >= table_size):
        raise ValueError(
            f"indices must lie in [0, {table_size}), got min {indices.min()} max {indices.max()}"
        )
    return np.bincount(indices, minlength=table_size).astype(float)


@dataclass(frozen=True, eq=False)
class TileCoder:
    """A hashed tile coder over the box [low, high]: ``coder(state)`` returns the active table entries.

    Args:
        low, high: the box the tilings span, arrays of shape (d,).
        n_tilings: number of offset tilings. Default 8.
        tiles_per_dim: tiles per dimension per tiling. Default 8.
        table_size: hashed table size. Default 4096 (8 tilings x 9 x 9 tiles = 648 distinct tiles fit easily).
    """

    low: np.ndarray
    high: np.ndarray
    n_tilings: int = 8
    tiles_per_dim: int = 8
    table_size: int = 4096

    def __call__(self, state: np.ndarray) -> np.ndarray:
        return tile_indices(state, self.low, self.high, self.n_tilings, self.tiles_per_dim, self.table_size)

    def features(self, state: np.ndarray) -> np.ndarray:
        """phi(state), shape (table_size,)."""
        return feature_vector(self(state), self.table_size)
