"""Lesson 05's checks: the references pass, plausible wrong answers are caught with a diagnosing hint."""

import numpy as np
import pytest
from grading_helpers import assert_diagnosed

from course_lib import replay
from course_lib.grading.runner import run_check


def double_is_plain(rewards, next_q_online, next_q_target, terminated, gamma):
    return rewards + gamma * (1 - terminated) * next_q_target.max(dim=1).values


def double_roles_swapped(rewards, next_q_online, next_q_target, terminated, gamma):
    best = next_q_target.argmax(dim=1, keepdim=True)
    return rewards + gamma * (1 - terminated) * next_q_online.gather(1, best).squeeze(1)


def double_online_value(rewards, next_q_online, next_q_target, terminated, gamma):
    return rewards + gamma * (1 - terminated) * next_q_online.max(dim=1).values


def double_no_mask(rewards, next_q_online, next_q_target, terminated, gamma):
    best = next_q_online.argmax(dim=1, keepdim=True)
    return rewards + gamma * next_q_target.gather(1, best).squeeze(1)


def dueling_uncentred(value, advantage):
    return value + advantage


def dueling_max(value, advantage):
    return value + advantage - advantage.max(dim=1, keepdim=True).values


def dueling_batch_mean(value, advantage):
    return value + advantage - advantage.mean(dim=0, keepdim=True)


def update_leaf_only(tree, leaf, priority):
    tree[len(tree) // 2 + leaf] = priority


def update_adds(tree, leaf, priority):
    node = len(tree) // 2 + leaf
    tree[node] += priority
    while node > 1:
        node //= 2
        tree[node] = tree[2 * node] + tree[2 * node + 1]


def update_off_by_one(tree, leaf, priority):
    node = len(tree) // 2 + leaf - 1
    tree[node] = priority
    while node > 1:
        node //= 2
        tree[node] = tree[2 * node] + tree[2 * node + 1]


def update_adds_priority_to_ancestors(tree, leaf, priority):
    node = len(tree) // 2 + leaf
    tree[node] = priority
    while node > 1:
        node //= 2
        tree[node] += priority


def find_left_on_equal(tree, prefix):
    node, n_leaves = 1, len(tree) // 2
    while node < n_leaves:
        if prefix <= tree[2 * node]:
            node = 2 * node
        else:
            prefix -= tree[2 * node]
            node = 2 * node + 1
    return node - n_leaves


def find_no_subtract(tree, prefix):
    node, n_leaves = 1, len(tree) // 2
    while node < n_leaves:
        node = 2 * node if prefix < tree[2 * node] else 2 * node + 1
    return node - n_leaves


def find_returns_node(tree, prefix):
    node, n_leaves = 1, len(tree) // 2
    while node < n_leaves:
        if prefix < tree[2 * node]:
            node = 2 * node
        else:
            prefix -= tree[2 * node]
            node = 2 * node + 1
    return node


def find_linear_scan(tree, prefix):  # correct, only slower: must pass
    return int(np.searchsorted(np.cumsum(tree[len(tree) // 2 :]), prefix, side="right"))


def n_step_gamma_n_minus_1(rewards, gamma, bootstrap_value, terminated):
    n = len(rewards)
    g = sum(gamma**k * r for k, r in enumerate(rewards))
    return g + (0.0 if terminated else gamma ** (n - 1) * bootstrap_value)


def n_step_ignores_terminal(rewards, gamma, bootstrap_value, terminated):
    return sum(gamma**k * r for k, r in enumerate(rewards)) + gamma ** len(rewards) * bootstrap_value


def n_step_undiscounted_rewards(rewards, gamma, bootstrap_value, terminated):
    return sum(rewards) + (0.0 if terminated else gamma ** len(rewards) * bootstrap_value)


def n_step_first_reward_discounted(rewards, gamma, bootstrap_value, terminated):
    # the off-by-one of reading rewards[k] as R_{t+k} while writing gamma^(k+1): R_{t+1} discounted once
    g = sum(gamma ** (k + 1) * r for k, r in enumerate(rewards))
    return g + (0.0 if terminated else gamma ** len(rewards) * bootstrap_value)


def update_returns_new_tree(tree, leaf, priority):  # right values, but the caller's tree is untouched
    tree = tree.copy()
    replay.sum_tree_update(tree, leaf, priority)
    return tree


MUTANTS = {
    "05.double_td_target": [double_is_plain, double_roles_swapped, double_online_value, double_no_mask],
    "05.dueling_aggregate": [dueling_uncentred, dueling_max, dueling_batch_mean],
    "05.sum_tree_update": [
        update_leaf_only,
        update_adds,
        update_off_by_one,
        update_adds_priority_to_ancestors,
        update_returns_new_tree,
    ],
    "05.sum_tree_find": [find_left_on_equal, find_no_subtract, find_returns_node],
    "05.n_step_return": [n_step_gamma_n_minus_1, n_step_ignores_terminal, n_step_undiscounted_rewards,
                         n_step_first_reward_discounted],
}


def test_a_correct_linear_scan_passes_the_find_check():
    assert run_check("05.sum_tree_find", find_linear_scan).passed


@pytest.mark.parametrize(
    "exercise_id,mutant,phrase",
    [
        ("05.double_td_target", double_is_plain, "plain DQN target"),
        ("05.double_td_target", double_roles_swapped, "swap the roles"),
        ("05.dueling_aggregate", dueling_uncentred, "centring"),
        ("05.dueling_aggregate", dueling_batch_mean, "dim 0"),
        ("05.sum_tree_update", update_leaf_only, "root did not change"),
        ("05.sum_tree_update", update_adds, "do not add"),
        ("05.sum_tree_update", update_off_by_one, "one slot too early"),
        ("05.sum_tree_update", update_returns_new_tree, "in place"),
        ("05.sum_tree_find", find_left_on_equal, "next leaf"),
        ("05.sum_tree_find", find_returns_node, "node - L"),
        ("05.n_step_return", n_step_gamma_n_minus_1, "gamma^(n-1)"),
        ("05.n_step_return", n_step_ignores_terminal, "terminal"),
        ("05.n_step_return", n_step_first_reward_discounted, "rewards[0] (R_{t+1}) counts fully"),
    ],
)
def test_hints_diagnose(exercise_id, mutant, phrase):
    assert_diagnosed(exercise_id, mutant, phrase)
