"""The course's figures: learning curves with confidence bands, and grid-world paths."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from course_lib.metrics import mean_ci


def curves_with_bands(ax: plt.Axes, curves: dict[str, np.ndarray], x: np.ndarray | None = None,
                      confidence: float = 0.95) -> plt.Axes:
    """Plot, for each label, the mean over runs (rows of the array) with a shaded confidence band."""
    for name, runs in curves.items():
        mean, half = mean_ci(runs, confidence)
        xs = np.arange(len(mean)) if x is None else x
        (line,) = ax.plot(xs, mean, label=name)
        ax.fill_between(xs, mean - half, mean + half, color=line.get_color(), alpha=0.25, linewidth=0)
    ax.legend()
    return ax


def grid_paths(ax: plt.Axes, shape: tuple[int, int], paths: dict[str, list[int]],
               special: dict[str, list[int]] | None = None) -> plt.Axes:
    """Draw state sequences on a rows x cols grid (states numbered row-major); ``special`` marks cells by name."""
    rows, cols = shape
    ax.set_xlim(-0.5, cols - 0.5)
    ax.set_ylim(rows - 0.5, -0.5)
    ax.set_xticks(np.arange(-0.5, cols), minor=True)
    ax.set_yticks(np.arange(-0.5, rows), minor=True)
    ax.grid(which="minor", color="0.8")
    ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
    for name, cells in (special or {}).items():
        r, c = np.divmod(np.asarray(cells), cols)
        ax.scatter(c, r, marker="s", s=250, label=name, alpha=0.6)
    for offset, (name, path) in zip(np.linspace(-0.12, 0.12, max(len(paths), 1)), paths.items()):
        r, c = np.divmod(np.asarray(path), cols)
        ax.plot(c + offset, r + offset, marker="o", markersize=3, linewidth=2, label=name)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=4, frameon=False)
    return ax


def tilings(ax: plt.Axes, offsets: np.ndarray, point: np.ndarray, span: int = 3, grids: int = 2) -> plt.Axes:
    """Draw offset tilings of a 2-D state space in tile units, and the tile of each tiling holding ``point``.

    Tiling t puts a point u in the tile floor(u + offsets[t]), so its tile boundaries lie at integers minus
    ``offsets[t]``.
    ``offsets`` has shape (n_tilings, 2) (e.g. ``tile_coding.tiling_offsets(8, 2)``); ``point`` is a state in
    tile units.
    The picture shows [0, span]^2, with the grid lines of the first ``grids`` tilings and the active tile of
    every tiling.
    """
    colours = plt.cm.viridis(np.linspace(0, 0.9, len(offsets)))
    for t, (offset, colour) in enumerate(zip(offsets, colours)):
        if t < grids:
            shift = offset % 1.0
            for edge in np.arange(-1, span + 2) - shift[0]:
                ax.axvline(edge, color=colour, linewidth=0.8, alpha=0.6)
            for edge in np.arange(-1, span + 2) - shift[1]:
                ax.axhline(edge, color=colour, linewidth=0.8, alpha=0.6)
        corner = np.floor(point + offset) - offset
        tile = plt.Rectangle(corner, 1, 1, facecolor=colour, edgecolor=colour, alpha=0.15, linewidth=1.5)
        ax.add_patch(tile)
    ax.plot(*point, "r*", markersize=14)
    ax.set_xlim(0, span)
    ax.set_ylim(0, span)
    ax.set_aspect("equal")
    return ax


def sum_tree(ax: plt.Axes, tree: np.ndarray, prefix: float | None = None) -> plt.Axes:
    """Draw a sum tree (layout of :func:`course_lib.replay.sum_tree_update`: node 1 the root, children 2i and
    2i + 1, leaves at L..2L-1) with each node's sum; with ``prefix``, highlight the search path
    :func:`course_lib.replay.sum_tree_find` takes for it and the leaf it picks."""
    n_leaves = len(tree) // 2
    depth = int(np.log2(n_leaves))
    path: set[int] = set()
    if prefix is not None:
        node, remaining = 1, prefix
        path.add(node)
        while node < n_leaves:
            left = 2 * node
            if remaining < tree[left]:
                node = left
            else:
                node, remaining = left + 1, remaining - tree[left]
            path.add(node)
    for node in range(1, 2 * n_leaves):
        level = int(np.log2(node))
        x = (node - 2**level + 0.5) / 2**level
        y = depth - level
        if node < n_leaves:
            for child in (2 * node, 2 * node + 1):
                cx = (child - 2 ** (level + 1) + 0.5) / 2 ** (level + 1)
                on_path = node in path and child in path
                ax.plot([x, cx], [y, y - 1], color="crimson" if on_path else "0.6",
                        linewidth=2 if on_path else 1)
        style = dict(boxstyle="round", facecolor="mistyrose" if node in path else "white",
                     edgecolor="crimson" if node in path else "0.4")
        text = f"{tree[node]:g}" if node < n_leaves else f"leaf {node - n_leaves}\n{tree[node]:g}"
        ax.text(x, y, text, ha="center", va="center", fontsize=8, bbox=style)
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.6, depth + 0.6)
    ax.axis("off")
    return ax
