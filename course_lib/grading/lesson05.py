"""Checks of lesson 05 (DQN variants): the Double DQN target, the dueling aggregation, the sum tree's update
and prefix-sum search, and the n-step return."""

from __future__ import annotations

import numpy as np
import torch

from course_lib import nets, replay
from course_lib.agents import dqn
from course_lib.grading.expect import CheckFailed, as_array, expect, expect_close, expect_equal, expect_shape
from course_lib.grading.registry import exercise


def _tensor(array) -> torch.Tensor:
    return torch.as_tensor(np.asarray(array, dtype=np.float32))


@exercise("05.double_td_target", points=2, reference=dqn.double_td_target)
def double_td_target(fn, rng):
    """y = r + gamma (1 - terminated) Q_target(s', argmax_a' Q_online(s', a'))."""
    cases = [
        (
            np.array([1.0, 2.0]),
            np.array([[1.0, 3.0], [5.0, 4.0]]),
            np.array([[10.0, 20.0], [30.0, 40.0]]),
            np.array([0.0, 0.0]),
            0.5,
        )
    ]
    for _ in range(8):
        b, a = int(rng.integers(1, 9)), int(rng.integers(2, 6))
        cases.append(
            (
                rng.normal(size=b),
                rng.normal(size=(b, a)),
                rng.normal(size=(b, a)) * 2,
                (rng.random(b) < 0.3).astype(float),
                float(rng.uniform(0.5, 1)),
            )
        )
    for rewards, online, target, terminated, gamma in cases:
        got = fn(_tensor(rewards), _tensor(online), _tensor(target), _tensor(terminated), gamma)
        if got is None:
            raise CheckFailed("your function returned None: return the tensor of targets y.")
        rows = np.arange(len(rewards))
        chosen = online.argmax(axis=1)
        want = rewards + gamma * (1 - terminated) * target[rows, chosen]
        got = expect_shape(got, want.shape, "y")
        if np.allclose(got, want, atol=1e-5):
            continue
        keep = gamma * (1 - terminated)
        mistakes = [
            (
                rewards + keep * target.max(axis=1),
                "took max over the target network's values: that is the plain DQN target. Let the ONLINE "
                "network choose the action (argmax) and the TARGET network evaluate it.",
            ),
            (
                rewards + keep * online.max(axis=1),
                "used the online network's value of its own best action; the "
                "target network must evaluate it.",
            ),
            (
                rewards + keep * online[rows, target.argmax(axis=1)],
                "let the target network choose and the online network evaluate: swap the roles.",
            ),
            (
                rewards + gamma * target[rows, chosen],
                "bootstrapped from terminal states: multiply by (1 - terminated).",
            ),
        ]
        for value, hint in mistakes:
            if np.allclose(got, value, atol=1e-5):
                raise CheckFailed(f"y is off: it looks like you {hint}")
        expect_close(
            got, want, "y", hint="argmax with next_q_online, value from next_q_target at that action."
        )


@exercise("05.dueling_aggregate", points=2, reference=nets.dueling_aggregate)
def dueling_aggregate(fn, rng):
    """Q(s, a) = V(s) + A(s, a) - mean over a' of A(s, a')."""
    cases = [(np.array([[1.0], [2.0]]), np.array([[1.0, 3.0], [0.0, 0.0]]))]
    cases += [
        (rng.normal(size=(b, 1)), rng.normal(size=(b, a)) * 2) for b, a in ((3, 4), (1, 2), (5, 3), (4, 6))
    ]
    for value, advantage in cases:
        got = fn(_tensor(value), _tensor(advantage))
        if got is None:
            raise CheckFailed("your function returned None: return the tensor of Q-values.")
        want = value + advantage - advantage.mean(axis=1, keepdims=True)
        got = expect_shape(got, want.shape, "Q")
        if np.allclose(got, want, atol=1e-5):
            continue
        centred = advantage - advantage.mean(axis=1, keepdims=True)
        mistakes = [
            (
                value + advantage,
                "added V and A without centring A: subtract the mean advantage of each state, "
                "or V and A are not identifiable.",
            ),
            (
                value + advantage - advantage.max(axis=1, keepdims=True),
                "subtracted the max advantage; the course (and Wang et al.'s experiments) use the mean.",
            ),
            (
                value + advantage - advantage.mean(axis=0, keepdims=True),
                "averaged the advantages over the batch "
                "(dim 0); average over the actions of each state (dim 1).",
            ),
            (centred, "left out V(s)."),
        ]
        for wrong, hint in mistakes:
            if wrong.shape == want.shape and np.allclose(got, wrong, atol=1e-5):
                raise CheckFailed(f"Q is off: it looks like you {hint}")
        expect_close(
            got, want, "Q", hint="V(s) + A(s, a) - mean_a' A(s, a'), broadcasting V over the actions."
        )


def _random_tree(rng, n_leaves: int, integer: bool = False) -> np.ndarray:
    tree = np.zeros(2 * n_leaves)
    leaves = rng.integers(0, 6, size=n_leaves).astype(float) if integer else rng.random(n_leaves) * 5
    replay.sum_tree_update(tree, np.arange(n_leaves), leaves)
    return tree


@exercise("05.sum_tree_update", points=2, reference=replay.sum_tree_update)
def sum_tree_update(fn, rng):
    """In place: tree[L + leaf] = priority, and every ancestor again holds the sum of its two children."""
    for n_leaves in (1, 2, 4, 8, 16, 8, 32):
        tree = _random_tree(rng, n_leaves)
        for _ in range(3):
            leaf, priority = int(rng.integers(n_leaves)), float(rng.random() * 5)
            got, want = tree.copy(), tree.copy()
            fn(got, leaf, priority)
            replay.sum_tree_update(want, leaf, priority)
            if np.allclose(got, want):
                tree = want
                continue
            node = n_leaves + leaf
            expect(
                not np.array_equal(got, tree),
                "the tree you were given did not change: update that array in place (tree[i] = ...); "
                "building and returning a new one leaves the caller's tree as it was.",
            )
            expect(
                np.isclose(got[node], priority) or not np.isclose(got[node - 1], priority),
                f"leaf {leaf} lives at index L + leaf = {n_leaves} + {leaf} of the array; you wrote the "
                "priority one slot too early.",
            )
            expect(
                np.isclose(got[node], priority),
                "the leaf should hold the new priority (set it; do not add it to the old one).",
            )
            expect(
                not np.isclose(got[1], tree[1]) or np.isclose(want[1], tree[1]),
                "the root did not change: after setting the leaf, walk up (node //= 2) and recompute each "
                "parent as the sum of its two children.",
            )
            wrong = np.flatnonzero(~np.isclose(got, want))
            raise CheckFailed(
                f"after the update, node {wrong[0]} does not equal the sum of its children "
                "(every node on the path from the leaf to the root must be repaired)."
            )


@exercise("05.sum_tree_find", points=2, reference=replay.sum_tree_find)
def sum_tree_find(fn, rng):
    """The leaf j with sum(leaves[:j]) <= prefix < sum(leaves[:j+1])."""
    for n_leaves in (1, 2, 4, 8, 16, 32):
        tree = _random_tree(rng, n_leaves, integer=True)
        if tree[1] == 0:
            replay.sum_tree_update(tree, 0, 1.0)
        leaves = tree[n_leaves:]
        bounds = np.cumsum(leaves)
        prefixes = list(rng.random(6) * tree[1]) + [0.0] + [b for b in bounds[:-1] if b < tree[1]]
        for prefix in prefixes:
            got = fn(tree.copy(), float(prefix))
            want = int(np.searchsorted(bounds, prefix, side="right"))
            if isinstance(got, (np.ndarray, torch.Tensor)) and np.size(got) == 1:
                got = got.item()
            if not isinstance(got, (int, np.integer)):
                raise CheckFailed(f"return the leaf index as an int, got {type(got).__name__}.")
            if int(got) == want + n_leaves:
                raise CheckFailed(
                    "you returned the node's index in the array; return the leaf number (node - L)."
                )
            if int(got) == want - 1 and prefix in bounds:
                raise CheckFailed(
                    f"prefix {prefix:g} equals the running sum up to leaf {want - 1}: it belongs "
                    f"to the next leaf (go left only when prefix < the left child's sum)."
                )
            expect_equal(
                int(got),
                want,
                f"the leaf for prefix {prefix:.4g}",
                hint="at each node: if prefix < sum of the left child go left, otherwise subtract "
                "that sum and go right.",
            )


@exercise("05.n_step_return", points=2, reference=replay.n_step_return)
def n_step_return(fn, rng):
    """G_{t:t+n} = sum_k gamma^k R_{t+k+1} + gamma^n (1 - terminated) bootstrap_value, n = len(rewards).

    ``rewards[k]`` is R_{t+k+1} (the reward of the step from S_{t+k}), as in Sutton & Barto's eq. 7.1.
    """
    cases = [
        ([1.0, 2.0, 3.0], 0.5, 10.0, False),
        ([1.0, 2.0, 3.0], 0.5, 10.0, True),
        ([4.0], 0.9, 2.0, False),
    ]
    for _ in range(12):
        n = int(rng.integers(1, 7))
        cases.append(
            (
                list(rng.normal(size=n)),
                float(rng.uniform(0.5, 1.0)),
                float(rng.normal() * 5),
                bool(rng.random() < 0.3),
            )
        )
    for rewards, gamma, bootstrap, terminated in cases:
        got = as_array(fn(list(rewards), gamma, bootstrap, terminated), "G")
        expect(got.shape == (), f"G should be one number, got shape {got.shape}.")
        r, n = np.array(rewards), len(rewards)
        discounts = gamma ** np.arange(n)
        want = float(discounts @ r + (0.0 if terminated else gamma**n * bootstrap))
        if np.isclose(got, want, atol=1e-6):
            continue
        tail = 0.0 if terminated else gamma**n * bootstrap
        mistakes = [
            (
                discounts @ r + (0.0 if terminated else gamma ** (n - 1) * bootstrap),
                "discounted the bootstrap by gamma^(n-1); after n rewards it is gamma^n.",
            ),
            (discounts @ r + gamma**n * bootstrap, "kept the bootstrap term after a terminal state."),
            (r.sum() + tail, "forgot to discount the rewards inside the n steps."),
            (
                gamma * discounts @ r + tail,
                "discounted the first reward too: rewards[0] (R_{t+1}) counts fully, rewards[1] (R_{t+2}) by "
                "gamma, ...",
            ),
        ]
        for value, hint in mistakes:
            if np.isclose(got, value, atol=1e-6):
                raise CheckFailed(f"G is off: it looks like you {hint}")
        expect_close(float(got), want, "G", hint="gamma**k times rewards[k], summed, plus gamma**n times the bootstrap value.")
