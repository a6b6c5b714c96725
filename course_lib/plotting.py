"""The course's figures: learning curves with confidence bands, grid-world values and paths, and slider panels
that still read right when the notebook is opened without a kernel."""

from __future__ import annotations

from typing import Callable

import matplotlib.pyplot as plt
import numpy as np

from course_lib.metrics import mean_ci


def curves_with_bands(ax: plt.Axes, curves: dict[str, np.ndarray], x: np.ndarray | None = None,
                      confidence: float = 0.95, bounds: tuple[float | None, float | None] = (None, None),
                      styles: dict[str, dict] | None = None) -> plt.Axes:
    """Plot, for each label, the mean over runs (rows of the array) with a shaded confidence band.

    The band is the Student-t interval of :func:`course_lib.metrics.mean_ci`, clipped to ``bounds``, the range the
    measured quantity can take (e.g. ``(0, 500)`` for a CartPole return, ``(1, None)`` for steps per episode):
    with few runs the t interval of a bounded quantity can poke out of its range, and a band below zero steps
    would only mislead.

    Args:
        ax: the axes to draw on.
        curves: label -> array (runs, points).
        x: the x value of each point (default 0, 1, ...).
        confidence: the interval's coverage (default 0.95).
        bounds: (lowest, highest) possible value; None for no bound (default: none).
        styles: label -> extra keyword arguments for that curve's ``ax.plot`` (markers, line style), e.g. to keep
            a curve visible that lies exactly on top of another.
    """
    low, high = (-np.inf if bounds[0] is None else bounds[0]), (np.inf if bounds[1] is None else bounds[1])
    for name, runs in curves.items():
        mean, half = mean_ci(runs, confidence)
        xs = np.arange(len(mean)) if x is None else x
        (line,) = ax.plot(xs, mean, label=name, **(styles or {}).get(name, {}))
        ax.fill_between(xs, np.clip(mean - half, low, high), np.clip(mean + half, low, high),
                        color=line.get_color(), alpha=0.25, linewidth=0)
    ax.legend()
    return ax


def grid_values(ax: plt.Axes, values: np.ndarray, shape: tuple[int, int], hidden: list[int] | None = None,
                fmt: str = "{:.0f}", cmap: str = "viridis") -> plt.Axes:
    """Draw one value per cell of a rows x cols grid (states numbered row-major) as a coloured map, each cell
    labelled with its value; cells in ``hidden`` (e.g. a cliff the agent never stands on) are left blank."""
    rows, cols = shape
    grid = np.asarray(values, dtype=float).reshape(rows, cols).copy()
    mask = np.zeros(rows * cols, dtype=bool)
    mask[list(hidden or [])] = True
    mask = mask.reshape(rows, cols)
    image = ax.imshow(np.ma.masked_array(grid, mask), cmap=cmap)
    for r in range(rows):
        for c in range(cols):
            if not mask[r, c]:
                ax.text(c, r, fmt.format(grid[r, c]), ha="center", va="center", fontsize=8,
                        color="white" if image.norm(grid[r, c]) < 0.5 else "black")
    ax.set_xticks([])
    ax.set_yticks([])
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


def slider_panel(function: Callable, **controls):
    """Show ``ipywidgets.interactive(function, **controls)``: sliders that redraw ``function``'s figure live.

    The same as ``ipywidgets.interact``, except that the text a notebook stores next to the live widget (what a
    viewer without a kernel shows: GitHub, a course website) is a sentence saying what the panel is, not the
    widget's ``interactive(children=...)`` repr. Put a static figure drawn by the same function at a few fixed
    settings under it, so the lesson reads completely without a kernel. Returns the panel.
    """
    import ipywidgets as widgets
    from IPython.display import display

    names = ", ".join(controls)

    class SliderPanel(widgets.interactive):
        def __repr__(self) -> str:
            return f"[Slider panel ({names}): it moves in a running notebook; fixed settings are drawn below.]"

    panel = SliderPanel(function, **controls)
    display(panel)
    return panel
