"""Agent checkpoints: one ``torch.save`` dict with a format tag, read back with ``weights_only=True``.

The format tag (e.g. ``"course_lib.dqn/1"``) says which agent wrote the file, so loading a file into the wrong
agent, or a file that is not a checkpoint at all, fails with a message instead of a confusing key error.
"""

from __future__ import annotations

from pathlib import Path

import torch


def save_checkpoint(path: str | Path, format: str, **state) -> None:
    """Write ``state`` (tensors, state dicts, numbers, strings, lists, dicts) with its ``format`` tag to
    ``path``."""
    torch.save({"format": format, **state}, path)


def load_checkpoint(path: str | Path, format: str) -> dict:
    """The dict :func:`save_checkpoint` wrote, loaded safely (``weights_only=True``); a clear error if
    ``path`` holds something else."""
    state = torch.load(path, weights_only=True)
    if not isinstance(state, dict) or state.get("format") != format:
        found = state.get("format") if isinstance(state, dict) else type(state).__name__
        raise ValueError(
            f"{path} is not a {format.split('.')[-1].split('/')[0].upper()} checkpoint "
            f"(expected format {format!r}, found {found!r})"
        )
    return state


__all__ = ["load_checkpoint", "save_checkpoint"]
