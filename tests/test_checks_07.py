"""Lesson 07's checks: the references agree with the game and the library (test_mutants.py and
test_grading_wire.py show that they pass); plausible wrong answers are caught with a hint that names the
mistake, in the notebook and through the batch grader's wire."""

import math

import numpy as np
import pytest
from grading_helpers import assert_diagnosed, assert_diagnosed_through_the_wire

from course_lib.envs.flappy import FlappyBirdEnv, rules
from course_lib.grading import lesson07, registry

# -- the references are the game's --------------------------------------------------------------------------


def test_the_bird_step_is_checked_against_the_games_own():
    # the reference is the function both games move their birds with (tests/test_flappy_rules.py tests it)
    assert registry.get("07.bird_step").reference is rules.bird_step
    assert not hasattr(lesson07, "bird_step")  # no restated copy of the frame in the checks


def test_flap_speeds_are_the_environments():
    assert lesson07.flap_speeds(3, 9.0).tolist() == [0.0, 4.5, 9.0]
    assert FlappyBirdEnv(n_actions=16, flap_force=9.0)._speeds == lesson07.flap_speeds(16, 9.0).tolist()


# -- 07.flap_speeds -----------------------------------------------------------------------------------------


def speeds_over_n(n, force):
    return force * np.arange(n) / n


def speeds_floor_division(n, force):
    return force * (np.arange(n) // (n - 1))


def speeds_no_idle(n, force):
    return force * (np.arange(n) + 1) / n


def speeds_reversed(n, force):
    return force * np.arange(n)[::-1] / (n - 1)


def speeds_flaps_only(n, force):
    return force * np.arange(1, n) / (n - 1)


# -- 07.bird_step -------------------------------------------------------------------------------------------


def _fall(vel, g, vmax):
    return np.where(vel < vmax, vel + g, vel)


def step_gravity_on_flap(y, vel, flap, speed, g, vmax, floor):
    v = np.where(flap, -speed + g, _fall(vel, g, vmax))
    return y + np.minimum(v, floor - y), v


def step_adds_flap(y, vel, flap, speed, g, vmax, floor):
    v = np.where(flap, vel - speed, _fall(vel, g, vmax))
    return y + np.minimum(v, floor - y), v


def step_flaps_down(y, vel, flap, speed, g, vmax, floor):
    v = np.where(flap, speed, _fall(vel, g, vmax))
    return y + np.minimum(v, floor - y), v


def step_caps_velocity(y, vel, flap, speed, g, vmax, floor):
    v = np.where(flap, -speed, np.minimum(vel + g, vmax))
    return y + np.minimum(v, floor - y), v


def step_at_or_below_cap(y, vel, flap, speed, g, vmax, floor):
    v = np.where(flap, -speed, np.where(vel <= vmax, vel + g, vel))
    return y + np.minimum(v, floor - y), v


def step_always_gravity(y, vel, flap, speed, g, vmax, floor):
    v = np.where(flap, -speed, vel + g)
    return y + np.minimum(v, floor - y), v


def step_old_velocity(y, vel, flap, speed, g, vmax, floor):
    v = np.where(flap, -speed, _fall(vel, g, vmax))
    return y + np.minimum(vel, floor - y), v


def step_no_ground(y, vel, flap, speed, g, vmax, floor):
    v = np.where(flap, -speed, _fall(vel, g, vmax))
    return y + v, v


def step_wrong_way(y, vel, flap, speed, g, vmax, floor):
    v = np.where(flap, -speed, _fall(vel, g, vmax))
    return y - np.minimum(v, floor - y), v


def step_one_value(y, vel, flap, speed, g, vmax, floor):
    return rules.bird_step(y, vel, flap, speed, g, vmax, floor)[0]


# -- 07.exponential_epsilon ---------------------------------------------------------------------------------


def epsilon_to_zero(t, start, end, decay):
    return start * math.exp(-t / decay)


def epsilon_start_decays(t, start, end, decay):
    return end + start * math.exp(-t / decay)


def epsilon_times_decay(t, start, end, decay):
    return end + (start - end) * math.exp(-t * decay)


def epsilon_linear(t, start, end, decay):
    return max(end, start - (start - end) * t / decay)


def epsilon_rising(t, start, end, decay):
    return end + (start - end) * (1 - math.exp(-t / decay))


def epsilon_list(t, start, end, decay):
    return [end + (start - end) * math.exp(-t / decay)]


# -- 07.lvi and 07.dsp --------------------------------------------------------------------------------------


def _mean(d, w):
    d = np.asarray(d, dtype=float)
    out = np.convolve(d, np.ones(w) / w)[: len(d)]
    out[: w - 1] = np.nan
    return out


def _first_or_nan(mask, plus=1):
    hits = np.flatnonzero(mask)
    return float(hits[0] + plus) if hits.size else float("nan")


def _ref(d, dmax, normalized):
    return float(np.mean(d)) if normalized else dmax


def lvi_zero_based(d, x, w=50, dmax=1517, normalized=False):
    return _first_or_nan(_mean(d, w) >= x * _ref(d, dmax, normalized), plus=0)


def lvi_short_windows(d, x, w=50, dmax=1517, normalized=False):
    d = np.asarray(d, dtype=float)
    mean = np.convolve(d, np.ones(w))[: len(d)] / np.minimum(np.arange(1, len(d) + 1), w)
    return _first_or_nan(mean >= x * _ref(d, dmax, normalized))


def lvi_strict(d, x, w=50, dmax=1517, normalized=False):
    return _first_or_nan(_mean(d, w) > x * _ref(d, dmax, normalized))


def lvi_single_games(d, x, w=50, dmax=1517, normalized=False):
    return _first_or_nan(np.asarray(d) >= x * _ref(d, dmax, normalized))


def lvi_ignores_normalized(d, x, w=50, dmax=1517, normalized=False):
    return _first_or_nan(_mean(d, w) >= x * dmax)


def lvi_normalized_by_peak(d, x, w=50, dmax=1517, normalized=False):
    mean = _mean(d, w)
    return _first_or_nan(mean >= x * (np.nanmax(mean) if normalized else dmax))


def lvi_none_when_never(d, x, w=50, dmax=1517, normalized=False):
    hits = np.flatnonzero(_mean(d, w) >= x * _ref(d, dmax, normalized))
    return float(hits[0] + 1) if hits.size else None


def lvi_minus_one_when_never(d, x, w=50, dmax=1517, normalized=False):
    hits = np.flatnonzero(_mean(d, w) >= x * _ref(d, dmax, normalized))
    return float(hits[0] + 1) if hits.size else -1.0


def _start(d, x, w, dmax):
    hits = np.flatnonzero(_mean(d, w) >= x * dmax)
    return int(hits[0]) if hits.size else None


def dsp_after_crossing(d, x, w=50, dmax=1517):
    s = _start(d, x, w, dmax)
    return float("nan") if s is None else float(np.mean(np.asarray(d)[s + 1 :] >= x * dmax))


def dsp_every_game(d, x, w=50, dmax=1517):
    s = _start(d, x, w, dmax)
    return float("nan") if s is None else float(np.mean(np.asarray(d) >= x * dmax))


def dsp_strict(d, x, w=50, dmax=1517):
    s = _start(d, x, w, dmax)
    return float("nan") if s is None else float(np.mean(np.asarray(d)[s:] > x * dmax))


def dsp_over_all_games(d, x, w=50, dmax=1517):
    s = _start(d, x, w, dmax)
    return float("nan") if s is None else float(np.sum(np.asarray(d)[s:] >= x * dmax) / len(d))


def dsp_running_mean(d, x, w=50, dmax=1517):
    s = _start(d, x, w, dmax)
    return float("nan") if s is None else float(np.mean(_mean(d, w)[s:] >= x * dmax))


def dsp_count(d, x, w=50, dmax=1517):
    s = _start(d, x, w, dmax)
    return float("nan") if s is None else float(np.sum(np.asarray(d)[s:] >= x * dmax))


def dsp_zero_when_never(d, x, w=50, dmax=1517):
    s = _start(d, x, w, dmax)
    return 0.0 if s is None else float(np.mean(np.asarray(d)[s:] >= x * dmax))


# -- 07.capped_target ---------------------------------------------------------------------------------------


def _best(q):
    return np.asarray(q, float).max(axis=1)


def target_masks_the_cap(r, q, terminated, truncated, gamma):
    return r + gamma * (1 - (terminated | truncated)) * _best(q)


def target_masks_truncated(r, q, terminated, truncated, gamma):
    return r + gamma * (1 - truncated) * _best(q)


def target_cap_overrides_crash(r, q, terminated, truncated, gamma):
    return r + gamma * np.where(truncated, 1.0, 1.0 - terminated) * _best(q)


def target_no_mask(r, q, terminated, truncated, gamma):
    return r + gamma * _best(q)


def target_drops_crash_reward(r, q, terminated, truncated, gamma):
    return (1 - terminated) * (r + gamma * _best(q))


def target_no_gamma(r, q, terminated, truncated, gamma):
    return r + (1 - terminated) * _best(q)


def target_mean(r, q, terminated, truncated, gamma):
    return r + gamma * (1 - terminated) * np.asarray(q).mean(axis=1)


def target_max_over_batch(r, q, terminated, truncated, gamma):
    return r + gamma * (1 - terminated) * np.asarray(q).max()


def target_none(r, q, terminated, truncated, gamma):
    r + gamma * (1 - terminated) * _best(q)


def test_the_capped_target_is_the_agents():
    import torch

    from course_lib.agents.dqn import td_target

    rng = np.random.default_rng(4)
    for rewards, q, terminated, truncated, gamma in lesson07._target_cases(rng):
        want = td_target(torch.tensor(rewards), torch.tensor(q), torch.tensor(terminated), gamma).numpy()
        np.testing.assert_allclose(lesson07.capped_target(rewards, q, terminated, truncated, gamma), want)


MUTANTS = {
    "07.flap_speeds": [
        speeds_over_n,
        speeds_floor_division,
        speeds_no_idle,
        speeds_reversed,
        speeds_flaps_only,
    ],
    "07.bird_step": [
        step_gravity_on_flap,
        step_adds_flap,
        step_flaps_down,
        step_caps_velocity,
        step_at_or_below_cap,
        step_always_gravity,
        step_old_velocity,
        step_no_ground,
        step_wrong_way,
        step_one_value,
    ],
    "07.exponential_epsilon": [
        epsilon_to_zero,
        epsilon_start_decays,
        epsilon_times_decay,
        epsilon_linear,
        epsilon_rising,
        epsilon_list,
    ],
    "07.lvi": [
        lvi_zero_based,
        lvi_short_windows,
        lvi_strict,
        lvi_single_games,
        lvi_ignores_normalized,
        lvi_normalized_by_peak,
        lvi_none_when_never,
        lvi_minus_one_when_never,
    ],
    "07.capped_target": [
        target_masks_the_cap,
        target_masks_truncated,
        target_cap_overrides_crash,
        target_no_mask,
        target_drops_crash_reward,
        target_no_gamma,
        target_mean,
        target_max_over_batch,
        target_none,
    ],
    "07.dsp": [
        dsp_after_crossing,
        dsp_every_game,
        dsp_strict,
        dsp_over_all_games,
        dsp_running_mean,
        dsp_count,
        dsp_zero_when_never,
    ],
}


@pytest.mark.parametrize(
    "exercise_id,mutant,phrase",
    [
        ("07.flap_speeds", speeds_over_n, "divided by |A|"),
        ("07.flap_speeds", speeds_floor_division, "integer division"),
        ("07.flap_speeds", speeds_no_idle, "action 0 idles"),
        ("07.flap_speeds", speeds_reversed, "reversed the order"),
        ("07.flap_speeds", speeds_flaps_only, "has force 0"),
        ("07.bird_step", step_gravity_on_flap, "gravity in a flap frame"),
        ("07.bird_step", step_adds_flap, "SETS it to -J"),
        ("07.bird_step", step_flaps_down, "flapped downward"),
        ("07.bird_step", step_caps_velocity, "capped the velocity"),
        ("07.bird_step", step_at_or_below_cap, "(strictly)"),
        ("07.bird_step", step_always_gravity, "at any speed"),
        ("07.bird_step", step_old_velocity, "old velocity"),
        ("07.bird_step", step_no_ground, "sink into the ground"),
        ("07.bird_step", step_wrong_way, "moved the wrong way"),
        ("07.bird_step", step_one_value, "return a pair"),
        ("07.exponential_epsilon", epsilon_to_zero, "forgot eps_end"),
        ("07.exponential_epsilon", epsilon_start_decays, "decayed eps_start itself"),
        ("07.exponential_epsilon", epsilon_times_decay, "multiplied t by decay"),
        ("07.exponential_epsilon", epsilon_linear, "annealed linearly"),
        ("07.exponential_epsilon", epsilon_rising, "inverted the schedule"),
        ("07.exponential_epsilon", epsilon_list, "one number"),
        ("07.lvi", lvi_zero_based, "counted from 0"),
        ("07.lvi", lvi_short_windows, "before the first full window"),
        ("07.lvi", lvi_strict, "used >"),
        ("07.lvi", lvi_single_games, "single games"),
        ("07.lvi", lvi_ignores_normalized, "ignored normalized"),
        ("07.lvi", lvi_normalized_by_peak, "largest running mean"),
        ("07.lvi", lvi_none_when_never, "return float('nan')"),
        ("07.lvi", lvi_minus_one_when_never, "should be nan"),
        ("07.dsp", dsp_after_crossing, "started after the crossing game"),
        ("07.dsp", dsp_every_game, "counted every game"),
        ("07.dsp", dsp_strict, "used >"),
        ("07.dsp", dsp_over_all_games, "divided by all games"),
        ("07.dsp", dsp_running_mean, "compared the running mean"),
        ("07.dsp", dsp_count, "returned a count"),
        ("07.dsp", dsp_zero_when_never, "should be nan"),
        ("07.capped_target", target_masks_the_cap, "stopped bootstrapping at the 20-pipe cap"),
        ("07.capped_target", target_masks_truncated, "masked with truncated instead of terminated"),
        ("07.capped_target", target_cap_overrides_crash, "let the cap override a crash"),
        ("07.capped_target", target_no_mask, "bootstrapped after a crash"),
        ("07.capped_target", target_drops_crash_reward, "dropped the crash's reward"),
        ("07.capped_target", target_no_gamma, "forgot the discount gamma"),
        ("07.capped_target", target_mean, "averaged over the actions"),
        ("07.capped_target", target_max_over_batch, "whole batch"),
        ("07.capped_target", target_none, "forget a `return`"),
    ],
)
def test_hints_diagnose(exercise_id, mutant, phrase):
    assert_diagnosed(exercise_id, mutant, phrase)


@pytest.mark.parametrize(
    "exercise_id,mutant,phrase",
    [
        ("07.bird_step", step_caps_velocity, "capped the velocity"),
        ("07.exponential_epsilon", epsilon_to_zero, "forgot eps_end"),
        ("07.lvi", lvi_zero_based, "counted from 0"),
        ("07.dsp", dsp_after_crossing, "started after the crossing game"),
        ("07.capped_target", target_masks_the_cap, "stopped bootstrapping at the 20-pipe cap"),
    ],
)
def test_mutants_are_diagnosed_through_the_wire(call, exercise_id, mutant, phrase):  # noqa: F811
    assert_diagnosed_through_the_wire(call, exercise_id, mutant, phrase)
