"""Lesson 10's checks (the reward, the track's ends, the action map, the running observation statistics): the
references pass, plausible wrong answers are caught with a diagnosing hint."""

import numpy as np
import pytest
from grading_helpers import assert_diagnosed

from course_lib.envs.humanoid.race import race_end, reward_terms
from course_lib.envs.humanoid.task import command_from_action
from course_lib.grading.lesson10 import running_moments
from course_lib.grading.runner import run_check

# -- 10.reward_terms -------------------------------------------------------------------------------


def _terms(velocity, command, y, finished, left, fell, **changes):
    terms = reward_terms(velocity, command, y, finished, left, fell)
    v_x, v_y, v_theta = velocity
    formulas = {
        "forward_squared": ("forward", v_x**2),
        "velocity_prose": ("velocity", -0.05 * (v_theta**2 + v_y**2)),
        "velocity_no_theta": ("velocity", -0.005 * v_y**2),
        "action_plus": ("action", 0.05 * float(np.sum(np.square(command)))),
        "action_abs": ("action", -0.05 * float(np.sum(np.abs(command)))),
        "lateral_abs": ("lateral", -0.05 * abs(y)),
        "lateral_linear": ("lateral", -0.05 * y),
        "finish_minus": ("finish", -50.0 * finished),
        "leave_plus": ("leave", 10.0 * left),
        "fall_on_leave": ("fall", -10.0 * (left or fell)),
    }
    for name in changes:
        key, value = formulas[name]
        terms[key] = value
    return terms


def reward_forward_squared(*args):
    return _terms(*args, forward_squared=True)


def reward_prose_coefficient(*args):
    return _terms(*args, velocity_prose=True)


def reward_no_theta(*args):
    return _terms(*args, velocity_no_theta=True)


def reward_action_plus(*args):
    return _terms(*args, action_plus=True)


def reward_action_abs(*args):
    return _terms(*args, action_abs=True)


def reward_lateral_abs(*args):
    return _terms(*args, lateral_abs=True)


def reward_lateral_linear(*args):
    return _terms(*args, lateral_linear=True)


def reward_finish_minus(*args):
    return _terms(*args, finish_minus=True)


def reward_leave_plus(*args):
    return _terms(*args, leave_plus=True)


def reward_fall_on_leave(*args):
    return _terms(*args, fall_on_leave=True)


def reward_total_only(*args):
    return sum(reward_terms(*args).values())


def reward_missing_fall(*args):
    terms = reward_terms(*args)
    del terms["fall"]
    return terms


# -- 10.race_end -----------------------------------------------------------------------------------


def end_strict_finish(x, y, track_length, half_width):
    return bool(x > track_length), bool(abs(y) > half_width)


def end_border_leaves(x, y, track_length, half_width):
    return bool(x >= track_length), bool(abs(y) >= half_width)


def end_one_border(x, y, track_length, half_width):
    return bool(x >= track_length), bool(y > half_width)


def end_swapped(x, y, track_length, half_width):
    return bool(abs(y) > half_width), bool(x >= track_length)


def end_numbers(x, y, track_length, half_width):
    return int(x >= track_length), int(abs(y) > half_width)


# -- 10.command_from_action ------------------------------------------------------------------------


def command_no_clip(a, low, high):
    return low + (a + 1.0) * (high - low) / 2.0


def command_symmetric(a, low, high):
    return np.clip(a, -1, 1) * high


def command_not_halved(a, low, high):
    return low + (np.clip(a, -1, 1) + 1.0) * (high - low)


def command_from_unit(a, low, high):
    return low + np.clip(a, -1, 1) * (high - low)


def command_flat(a, low, high):
    return (low + (np.clip(a, -1, 1) + 1.0) * (high - low) / 2.0).ravel()


# -- 10.running_moments ---------------------------------------------------------------------------


def _merge(mean, var, count, batch, ddof=0, cross=True, divide_by_one_less=False):
    """The parallel merge, written out here on its own, with the switches its mutants flip."""
    n, batch_mean = len(batch), batch.mean(axis=0)
    batch_var = batch.var(axis=0, ddof=ddof if n > 1 else 0)
    delta, total = batch_mean - mean, count + n
    squares = var * count + batch_var * n + (delta**2 * count * n / total if cross else 0.0)
    return mean + delta * n / total, squares / (total - 1 if divide_by_one_less else total), count + n


def moments(mean, var, count, batch):
    return _merge(mean, var, count, batch)


def moments_equal_means(mean, var, count, batch):
    new_mean, new_var, total = _merge(mean, var, count, batch)
    return (mean + batch.mean(axis=0)) / 2, new_var, total


def moments_sample_variance(mean, var, count, batch):
    return _merge(mean, var, count, batch, ddof=1)


def moments_no_cross_term(mean, var, count, batch):
    return _merge(mean, var, count, batch, cross=False)


def moments_one_less(mean, var, count, batch):
    return _merge(mean, var, count, batch, divide_by_one_less=True)


def moments_average_variances(mean, var, count, batch):
    new_mean, _, total = _merge(mean, var, count, batch)
    return new_mean, (var + batch.var(axis=0)) / 2, total


def moments_old_count(mean, var, count, batch):
    new_mean, new_var, _ = _merge(mean, var, count, batch)
    return new_mean, new_var, count


def moments_pair(mean, var, count, batch):
    return _merge(mean, var, count, batch)[:2]


MUTANTS = {
    "10.running_moments": [
        moments_equal_means,
        moments_sample_variance,
        moments_no_cross_term,
        moments_one_less,
        moments_average_variances,
        moments_old_count,
        moments_pair,
    ],
    "10.reward_terms": [
        reward_forward_squared,
        reward_prose_coefficient,
        reward_no_theta,
        reward_action_plus,
        reward_action_abs,
        reward_lateral_abs,
        reward_lateral_linear,
        reward_finish_minus,
        reward_leave_plus,
        reward_fall_on_leave,
        reward_total_only,
        reward_missing_fall,
    ],
    "10.race_end": [end_strict_finish, end_border_leaves, end_one_border, end_swapped, end_numbers],
    "10.command_from_action": [command_no_clip, command_symmetric, command_not_halved, command_from_unit, command_flat],
}


@pytest.mark.parametrize(
    "exercise_id,reference",
    [("10.reward_terms", reward_terms), ("10.race_end", race_end), ("10.command_from_action", command_from_action),
     ("10.running_moments", moments), ("10.running_moments", running_moments)],
)
def test_references_pass(exercise_id, reference):
    result = run_check(exercise_id, reference)
    assert result.passed, result.message


@pytest.mark.parametrize(
    "exercise_id,mutant,phrase",
    [
        ("10.reward_terms", reward_forward_squared, "squared v_x"),
        ("10.reward_terms", reward_prose_coefficient, "prose's 0.05"),
        ("10.reward_terms", reward_no_theta, "left v_theta out"),
        ("10.reward_terms", reward_action_plus, "added the action cost"),
        ("10.reward_terms", reward_action_abs, "|u|"),
        ("10.reward_terms", reward_lateral_abs, "did not square y"),
        ("10.reward_terms", reward_lateral_linear, "did not square y"),
        ("10.reward_terms", reward_finish_minus, "subtracted the finish bonus"),
        ("10.reward_terms", reward_leave_plus, "added the track-exit term"),
        ("10.reward_terms", reward_fall_on_leave, "for leaving the track too"),
        ("10.reward_terms", reward_total_only, "return a dict"),
        ("10.reward_terms", reward_missing_fall, "missing fall"),
        ("10.race_end", end_strict_finish, "exactly on the finish line"),
        ("10.race_end", end_border_leaves, "on a border line is still on the track"),
        ("10.race_end", end_one_border, "two borders"),
        ("10.race_end", end_swapped, "finished is wrong"),
        ("10.race_end", end_numbers, "two booleans"),
        ("10.command_from_action", command_no_clip, "forgot to clip"),
        ("10.command_from_action", command_symmetric, "symmetric"),
        ("10.command_from_action", command_not_halved, "forgot to halve"),
        ("10.command_from_action", command_from_unit, "mapped [0, 1]"),
        ("10.command_from_action", command_flat, "the action's shape"),
        ("10.running_moments", moments_equal_means, "averaged the two means as equals"),
        ("10.running_moments", moments_sample_variance, "sample variance (ddof = 1)"),
        ("10.running_moments", moments_no_cross_term, "left out delta^2 count n"),
        ("10.running_moments", moments_one_less, "divide by count + n."),
        ("10.running_moments", moments_average_variances, "averaged the two variances"),
        ("10.running_moments", moments_old_count, "kept the old count"),
        ("10.running_moments", moments_pair, "the triple (mean, var, count)"),
    ],
)
def test_hints_diagnose(exercise_id, mutant, phrase):
    assert_diagnosed(exercise_id, mutant, phrase)
