"""GetOpen's congestion: how crowded each point of a grid over the region is, as one or more players see it.

The congestion of grid point g for player i is the sum over the other players j of 1 / (|g - p_j| + 1e-9) (the
keepaway framework's ``WorldModel::getCongestion``), and GetOpen moves a keeper to the least congested point whose
pass lane is open (``skills``).

The grid is GRID_SIZE x GRID_SIZE points over the region less a border of GRID_BORDER of its size on each side
(5 x 5 and 15% in the framework).

One :class:`Congestion` computes it for several views of the game at once, every player of every view at every
point, in one pass of a few numpy calls: the true world (one view, every keeper's row) or the keepers' own world
models (one view each, each keeper's own row). With five players and 25 points, numpy's cost is its per-call
overhead, so one pass over three views costs little more than one over a single view; each element is computed
by the same operations as with a single view, so the results are the same doubles.
"""

from __future__ import annotations

import functools

import numpy as np

from course_lib.envs.keepaway.physics import World

GRID_SIZE, GRID_BORDER = 5, 0.15


@functools.lru_cache(maxsize=16)
def grid_points(half_x: float, half_y: float) -> tuple[np.ndarray, tuple[float, ...], tuple[float, ...]]:
    """GetOpen's grid over a region of half-sizes half_x by half_y metres: the points as a complex row
    ``x + iy`` of shape (1, GRID_SIZE^2) (read-only, shared), and their x and y (x major)."""
    xs = np.linspace(-half_x * (1 - 2 * GRID_BORDER), half_x * (1 - 2 * GRID_BORDER), GRID_SIZE)
    ys = np.linspace(-half_y * (1 - 2 * GRID_BORDER), half_y * (1 - 2 * GRID_BORDER), GRID_SIZE)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    grid_x, grid_y = gx.ravel(), gy.ravel()
    row = (grid_x + 1j * grid_y)[None, :]
    row.flags.writeable = False
    return row, tuple(grid_x.tolist()), tuple(grid_y.tolist())


class Congestion:
    """Congestion at the grid points for the players of some views of one cycle, recomputed when the views move
    on a cycle.

    Args:
        worlds: the views (a ``physics.World`` each, all with the same players), for example the simulator
            alone, or the keepers' world models; they must all be at the same cycle when asked.
        half_x: half the region's length in metres (the grid: :func:`grid_points`).
        half_y: half the region's width in metres.
        positions: optional ``(x, y)``, two (V, N) arrays that always hold the views' player positions (the world
            models' own arrays, ``perception.WorldModels.players``), read instead of the views' lists.

    Attributes:
        grid_x, grid_y: the grid points' coordinates (lists of G floats); ``least`` and ``order`` index them.
    """

    def __init__(self, worlds: list[World], half_x: float, half_y: float,
                 positions: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        if not worlds:
            raise ValueError("Congestion needs at least one view")
        self.worlds = list(worlds)
        self.positions = positions
        self.grid_row, self.grid_x, self.grid_y = grid_points(half_x, half_y)
        shape = (len(self.worlds), self.worlds[0].n, self.grid_row.shape[1])
        # buffers: the players' positions x + iy (filled through views of the real and imaginary parts), grid
        # point minus player, 1 / distance, its sum over the players, and values[v, j, g], player j's
        # congestion at point g in view v
        self._players = np.empty((*shape[:2], 1), dtype=complex)
        self._players_x, self._players_y = self._players.real[:, :, 0], self._players.imag[:, :, 0]
        self._diff = np.empty(shape, dtype=complex)
        self._inv = np.empty(shape)
        self._total = np.empty((shape[0], 1, shape[2]))   # the sum over the players, kept as (V, 1, G)
        self.values = np.empty(shape)
        self._least: list[list[int]] = []
        self._cycle: int | None = None

    def _compute(self) -> None:
        if self.positions is not None:
            self._players_x[:], self._players_y[:] = self.positions
        else:
            for v, world in enumerate(self.worlds):
                self._players_x[v] = world.px
                self._players_y[v] = world.py
        diff, inv = self._diff, self._inv
        np.subtract(self.grid_row, self._players, out=diff)
        np.abs(diff, out=inv)
        np.add(inv, 1e-9, out=inv)
        np.reciprocal(inv, out=inv)   # inv[v, j, g] = 1 / (|grid point g - player j| + 1e-9)
        np.subtract(np.add.reduce(inv, axis=1, keepdims=True, out=self._total), inv, out=self.values)
        self._least = self.values.argmin(axis=2).tolist()
        self._cycle = self.worlds[0].cycle

    def restart(self) -> None:
        """Forget this cycle's values: the views start a new episode, whose cycles count from 0 again."""
        self._cycle = None

    def least(self, view: int, i: int) -> int:
        """Index of the least congested grid point for player i in view ``view`` (the first, on a tie)."""
        if self._cycle != self.worlds[view].cycle:
            self._compute()
        return self._least[view][i]

    def order(self, view: int, i: int) -> list[int]:
        """Grid point indices by congestion for player i in view ``view``, least congested first (ties by index)."""
        if self._cycle != self.worlds[view].cycle:
            self._compute()
        return self.values[view, i].argsort(kind="stable").tolist()
