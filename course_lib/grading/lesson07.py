"""Checks of lesson 07 (Flappy Bird): the flap forces of an action space, one frame of the bird's physics,
the thesis' exponential epsilon schedule, its two measures of learning, LVI and DSP, and the DQN target of a
game that ends in a crash (terminated) or at the 20-pipe cap (truncated).

The bird's frame is checked against the games' own :func:`course_lib.envs.flappy.rules.bird_step`, which both
games move their birds with (in the batch grader's library it hands the call to the learner's function).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from course_lib import metrics, schedules
from course_lib.agents import dqn
from course_lib.envs.flappy import FlappyParams, rules
from course_lib.grading.expect import CheckFailed, as_array, expect, expect_close, expect_no_mistake
from course_lib.grading.registry import exercise


def flap_speeds(n_actions, flap_force):
    """J_i = J0 i / (|A| - 1) for i = 0 .. |A| - 1 (thesis eq. 5.1; action 0 idles)."""
    return np.array(FlappyParams(n_actions=int(n_actions), flap_force=float(flap_force)).flap_speeds())


def capped_target(rewards, next_q_values, terminated, truncated, gamma):
    """y = r + gamma (1 - terminated) max_a' Q(s', a') (the library's :func:`~course_lib.agents.dqn.td_target`):
    a crash (terminated) ends the game, the cap (truncated) only cuts it, so a truncated transition bootstraps;
    a transition both terminated and truncated is a crash."""
    del truncated  # a cut game's last state still has a future: the mask is the termination alone
    y = dqn.td_target(torch.as_tensor(np.asarray(rewards, dtype=float)),
                      torch.as_tensor(np.asarray(next_q_values, dtype=float)),
                      torch.as_tensor(np.asarray(terminated, dtype=bool)), gamma)
    return y.numpy()


def _number(value, what: str) -> float:
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise CheckFailed(f"{what} should be one number (a float), got {type(value).__name__}.")
    return float(value)


# ------------------------------------------------------------------------------------------------------------


@exercise("07.flap_speeds", points=1, reference=flap_speeds,
          also={"course_lib.envs.flappy.params.FlappyParams.flap_speeds": "list(fn(self.n_actions, self.flap_force))"})
def flap_speeds_check(fn, rng):
    """J_i = J0 i / (|A| - 1) for each action i, 0 for idle."""
    cases = [(2, 5.0), (3, 9.0), (4, 9.0), (16, 9.0), (5, 9.0)]
    cases += [(int(rng.integers(2, 20)), float(rng.uniform(1, 12))) for _ in range(4)]
    for n, force in cases:
        got = as_array(fn(n, force), "the flap forces")
        want = flap_speeds(n, force)
        i = np.arange(n)
        expect(
            got.shape == want.shape,
            f"with {n} actions there are {n} forces (action 0, idle, has force 0), got shape {got.shape}.",
        )
        expect_no_mistake(
            got,
            want,
            [
                (force * i / n, "divided by |A|; divide by |A| - 1, so that the last action flaps with J0."),
                (force * (i // (n - 1)), "used integer division i // (|A| - 1); divide with /."),
                (force * (i + 1) / n, "gave action 0 a flap; action 0 idles (force 0)."),
                (force * (n - 1 - i) / (n - 1), "reversed the order; action i flaps with J0 i / (|A| - 1)."),
            ],
            "the flap forces",
        )
        expect_close(got, want, "the flap forces", hint="J_i = J0 * i / (n_actions - 1) for i in range(n).")


# ------------------------------------------------------------------------------------------------------------


def _step_cases(rng):
    floor = 404.48 - 24
    cases = [
        # falling, flapping, at the fall-speed cap, one frame above the ground, exactly at v = v_max
        (
            np.array([244.0, 100.0, 200.0, 375.0, 50.0]),
            np.array([-9.0, 3.0, 11.0, 8.0, 10.0]),
            np.array([False, True, False, False, False]),
            np.array([5.0, 5.0, 5.0, 5.0, 5.0]),
            2.0,
            10.0,
            floor,
        ),
        (
            np.array([300.0, 120.0]),
            np.array([9.0, -4.0]),
            np.array([False, True]),
            np.array([9.0, 2.5]),
            1.0,
            10.0,
            floor,
        ),
    ]
    for _ in range(6):
        b = int(rng.integers(1, 9))
        speeds = rng.choice([2.5, 5.0, 9.0], size=b) * (
            1 + float(rng.choice([0.0, 2.0])) * rng.uniform(-1, 1, b)
        )
        cases.append(
            (
                rng.uniform(0, floor, size=b).round(2),
                rng.choice([-9.0, -5.0, 0.0, 3.0, 8.5, 9.0, 10.0, 11.0], size=b),
                rng.random(b) < 0.4,
                speeds,
                float(rng.choice([1.0, 2.0])),
                10.0,
                floor,
            )
        )
    return cases


# the game moves its birds by this frame: in the grader's library a game driven one frame meets the learner's own
@exercise("07.bird_step", points=2, reference=rules.bird_step)
def bird_step_check(fn, rng):
    """v' = -J on a flap, else v + g while v < v_max; y' = y + min(v', floor - y)."""
    for y, vel, flap, speed, g, vmax, floor in _step_cases(rng):
        before = (y.copy(), vel.copy())
        out = fn(y.copy(), vel.copy(), flap.copy(), speed.copy(), g, vmax, floor)
        if not isinstance(out, (tuple, list)) or len(out) != 2:
            raise CheckFailed("return a pair (new_y, new_vel).")
        got_y, got_v = as_array(out[0], "new_y"), as_array(out[1], "new_vel")
        want_y, want_v = rules.bird_step(*before, flap, speed, g, vmax, floor)
        expect(
            got_y.shape == want_y.shape and got_v.shape == want_v.shape,
            f"new_y and new_vel should have one entry per bird, shape {want_y.shape}.",
        )
        pulled = np.where(vel < vmax, vel + g, vel)
        expect_no_mistake(
            got_v,
            want_v,
            [
                (
                    np.where(flap, -speed + g, pulled),
                    "added gravity in a flap frame; a flap sets v = -J alone.",
                ),
                (np.where(flap, vel - speed, pulled), "added -J to the velocity; a flap SETS it to -J."),
                (np.where(flap, speed, pulled), "flapped downward: y points down, so a flap sets v = -J."),
                (
                    np.where(flap, -speed, np.minimum(vel + g, vmax)),
                    (
                        "capped the velocity at v_max; the game only stops adding gravity once v >= v_max "
                        "(v can pass v_max by less than one g)."
                    ),
                ),
                (
                    np.where(flap, -speed, np.where(vel <= vmax, vel + g, vel)),
                    "added gravity at v = v_max too; gravity acts while v < v_max (strictly).",
                ),
                (
                    np.where(flap, -speed, vel + g),
                    "added gravity at any speed; it acts only while v < v_max.",
                ),
            ],
            "new_vel",
        )
        expect_close(got_v, want_v, "new_vel", hint="v' = -J if flap, else v + g if v < v_max, else v.")
        expect_no_mistake(
            got_y,
            want_y,
            [
                (y + np.minimum(vel, floor - y), "moved with the old velocity; move with the new one, v'."),
                (y + want_v, "let the bird sink into the ground: move by min(v', floor - y)."),
                (y - np.minimum(want_v, floor - y), "moved the wrong way: y points down, y' = y + min(...)."),
            ],
            "new_y",
        )
        expect_close(got_y, want_y, "new_y", hint="y' = y + min(v', floor - y), with the new velocity v'.")


# ------------------------------------------------------------------------------------------------------------


@exercise("07.exponential_epsilon", points=1, reference=schedules.exponential_schedule)
def exponential_epsilon(fn, rng):
    """epsilon_t = eps_end + (eps_start - eps_end) e^{-t / decay} (thesis eq. 2.25)."""
    cases = [
        (0, 0.9, 0.001, 2500.0),
        (1000, 0.9, 0.001, 2500.0),
        (2500, 0.9, 0.001, 2500.0),
        (10_000, 0.9, 0.001, 2500.0),
        (100, 1.0, 0.1, 50.0),
        (20_000, 0.9, 0.001, 20_000.0),
    ]
    cases += [
        (
            int(rng.integers(0, 30_000)),
            float(rng.uniform(0.5, 1)),
            float(rng.uniform(0, 0.1)),
            float(rng.uniform(100, 10_000)),
        )
        for _ in range(6)
    ]
    for t, start, end, decay in cases:
        got = _number(fn(t, start, end, decay), "epsilon")
        want = schedules.exponential_schedule(t, start, end, decay)
        e = math.exp(-t / decay)
        expect_no_mistake(
            got,
            want,
            [
                (start * e, "forgot eps_end: the schedule decays towards eps_end, not towards 0."),
                (end + start * e, "decayed eps_start itself; it is (eps_start - eps_end) that decays."),
                (
                    end + (start - end) * math.exp(-t * decay),
                    "multiplied t by decay; divide: e^{-t / decay}.",
                ),
                (
                    max(end, start - (start - end) * t / decay),
                    "annealed linearly; the thesis' schedule decays exponentially, e^{-t / decay}.",
                ),
                (
                    end + (start - end) * (1 - e),
                    "inverted the schedule: epsilon starts at eps_start and falls.",
                ),
            ],
            "epsilon",
        )
        expect_close(got, want, "epsilon", hint="eps_end + (eps_start - eps_end) * exp(-t / decay).")


# ------------------------------------------------------------------------------------------------------------


def _curves(rng):
    """Hand-made training curves (durations), with thresholds some of them reach exactly."""
    ramp = np.concatenate([np.full(10, 20.0), np.linspace(20, 80, 30), np.full(20, 80.0)])
    cases = [
        (ramp, 0.5, 5, 100.0),
        (
            np.array([100.0, 10, 10, 10, 10, 60, 60, 40, 50, 50]),
            0.5,
            4,
            100.0,
        ),  # the first game alone is high
        (np.array([10.0, 20, 30, 40, 50, 60, 70, 80]), 0.5, 2, 100.0),  # the mean of 2 games hits 45, 55
        (np.array([40.0, 60, 40, 60, 50, 50, 90, 10]), 0.5, 2, 100.0),  # hits the threshold exactly
        (np.full(30, 30.0), 0.5, 5, 100.0),  # never reaches it
        (np.array([10.0, 10, 90, 90, 90, 20, 20, 90, 90, 20]), 0.6, 3, 100.0),
    ]
    for _ in range(6):
        n = int(rng.integers(20, 200))
        level = rng.uniform(0.3, 1.0) * 1517
        curve = np.minimum(
            level * (1 - np.exp(-np.arange(n) / rng.uniform(5, 50))) * rng.uniform(0.3, 1.7, n) + 40, 1517
        ).round()
        cases.append(
            (curve, float(rng.choice([0.1, 0.2, 0.3, 0.5, 0.7])), int(rng.choice([5, 10, 50])), 1517.0)
        )
    return cases


def _running(d, w):
    out = np.convolve(d, np.ones(w) / w)[: len(d)]
    out[: w - 1] = np.nan
    return out


def _first(mask) -> float:
    hits = np.flatnonzero(mask)
    return float(hits[0]) if hits.size else math.nan


def _expect_nan_or_number(got, want, what: str, never: str) -> bool:
    """True when the answer is nan as the reference's is; fails when only one of them is nan."""
    if math.isnan(want):
        expect(got is not None and math.isnan(got), f"{what} should be nan (float('nan')) when {never}.")
        return True
    expect(not math.isnan(got), f"{what} is nan on a case where the running mean does reach the threshold.")
    return False


@exercise("07.lvi", points=2, reference=metrics.lvi)
def lvi_check(fn, rng):
    """LVI_X = the number of games until the running mean (window w) first reaches X d_ref (d_ref = d_max, or
    the mean of all durations with normalized=True); nan if never."""
    for index, (d, x, w, dmax) in enumerate(_curves(rng)):
        for normalized in (False, True):
            out = fn(d.copy(), x, w, dmax, normalized)
            if out is None:
                raise CheckFailed("LVI is None: return float('nan') when the threshold is never reached.")
            got = _number(out, "LVI")
            want = metrics.lvi(d, x, w, dmax, normalized)
            reference = float(np.mean(d)) if normalized else dmax
            if _expect_nan_or_number(got, want, "LVI", "the running mean never reaches X d_ref"):
                continue
            mean = _running(d, w)
            shortened = np.convolve(d, np.ones(w))[: len(d)] / np.minimum(np.arange(1, len(d) + 1), w)
            expect_no_mistake(
                got,
                want,
                [
                    (want - 1, "counted from 0; LVI is a number of games, so the first game is 1."),
                    (
                        _first(shortened >= x * reference) + 1,
                        (
                            "averaged over the games so far before the first full window; the running mean "
                            "starts once w games are played (nan before)."
                        ),
                    ),
                    (
                        _first(mean > x * reference) + 1,
                        "used >; LVI counts the first game where the mean REACHES (>=) the threshold.",
                    ),
                    (_first(d >= x * reference) + 1, "looked at single games; compare the running mean."),
                    (
                        _first(mean >= x * dmax) + 1 if normalized else math.nan,
                        (
                            "ignored normalized: then the reference is the run's own asymptote, the mean of "
                            "all its durations, not d_max."
                        ),
                    ),
                    (
                        _first(mean >= x * np.nanmax(mean)) + 1
                        if normalized and np.nanmax(mean) != dmax
                        else math.nan,
                        "normalised by the largest running mean; the asymptote is the mean of all durations.",
                    ),
                ],
                "LVI",
            )
            expect_close(got, want, "LVI", hint=f"on hand-made curve {index} (normalized={normalized}).")


@exercise("07.dsp", points=2, reference=metrics.dsp)
def dsp_check(fn, rng):
    """DSP_X = from the game where the running mean first reaches X d_max (included) on, the share of games
    whose duration reaches X d_max; nan if the mean never does."""
    for index, (d, x, w, dmax) in enumerate(_curves(rng)):
        out = fn(d.copy(), x, w, dmax)
        if out is None:
            raise CheckFailed("DSP is None: return float('nan') when the threshold is never reached.")
        got = _number(out, "DSP")
        want = metrics.dsp(d, x, w, dmax)
        if _expect_nan_or_number(got, want, "DSP", "the running mean never reaches X d_max"):
            continue
        threshold = x * dmax
        start = int(_first(_running(d, w) >= threshold))
        after = d[start:]
        expect_no_mistake(
            got,
            want,
            [
                (
                    np.mean(d[start + 1 :] >= threshold) if start + 1 < len(d) else math.nan,
                    "started after the crossing game; it counts too (from LVI_X on, that game included).",
                ),
                (np.mean(d >= threshold), "counted every game; DSP counts only from the crossing game on."),
                (np.mean(after > threshold), "used >; a game counts when its duration reaches (>=) X d_max."),
                (
                    np.sum(after >= threshold) / len(d),
                    "divided by all games; divide by the games from the crossing on.",
                ),
                (
                    np.mean(_running(d, w)[start:] >= threshold),
                    "compared the running mean; DSP compares each game's own duration.",
                ),
                (float(np.sum(after >= threshold)), "returned a count; DSP is a share, between 0 and 1."),
            ],
            "DSP",
        )
        expect_close(got, want, "DSP", hint=f"on hand-made curve {index}.")


# ------------------------------------------------------------------------------------------------------------


def _target_cases(rng):
    """Batches of Flappy transitions: alive (+0.1), a pipe (+1), a crash (-1, terminated), the cap (truncated)
    and a crash in the cap's frame (both)."""
    cases = [
        (
            np.array([0.1, 1.0, -1.0, 0.1, -1.0]),
            np.array([[2.0, 3.0], [1.5, 0.5], [4.0, 4.5], [6.0, 5.0], [2.5, 3.5]]),
            np.array([False, False, True, False, True]),
            np.array([False, False, False, True, True]),
            0.99,
        )
    ]
    for _ in range(6):
        b, n = int(rng.integers(3, 12)), int(rng.choice([2, 3, 16]))
        terminated = rng.random(b) < 0.3
        truncated = rng.random(b) < 0.3
        truncated[0], terminated[0] = True, False  # every batch holds a cut game and a crash
        terminated[1] = True
        rewards = np.where(terminated, -1.0, rng.choice([0.1, 1.0], size=b))
        next_q = rng.normal(2.0, 1.5, size=(b, n))
        cases.append((rewards, next_q, terminated, truncated, float(rng.uniform(0.9, 0.999))))
    return cases


@exercise("07.capped_target", points=2, reference=capped_target,
          also={"course_lib.agents.dqn.td_target": None})
def capped_target_check(fn, rng):
    """y = r + gamma (1 - terminated) max_a' Q(s', a'); the 20-pipe cap (truncated) still bootstraps."""
    for rewards, next_q, terminated, truncated, gamma in _target_cases(rng):
        got = as_array(fn(rewards.copy(), next_q.copy(), terminated.copy(), truncated.copy(), gamma), "y")
        want = capped_target(rewards, next_q, terminated, truncated, gamma)
        expect(got.shape == want.shape, f"y should hold one target per transition, shape {want.shape}, got "
                                        f"{got.shape}: take the max over the actions (axis=1).")
        best, term, trunc = next_q.max(axis=1), terminated.astype(float), truncated.astype(float)
        expect_no_mistake(
            got,
            want,
            [
                (rewards + gamma * (1 - np.maximum(term, trunc)) * best,
                 "stopped bootstrapping at the 20-pipe cap: a truncated game is cut, not over, and its last "
                 "state still has a future; mask with terminated alone."),
                (rewards + gamma * (1 - trunc) * best,
                 "masked with truncated instead of terminated: a crash ends the game (y = r there), the cap "
                 "does not."),
                (rewards + gamma * np.where(trunc > 0, 1.0, 1 - term) * best,
                 "let the cap override a crash: a game that crashes in the cap's frame is over, y = r."),
                (rewards + gamma * best, "bootstrapped after a crash: multiply the bootstrap by (1 - terminated)."),
                ((1 - term) * (rewards + gamma * best),
                 "dropped the crash's reward: at a crash y = r (-1), not 0."),
                (rewards + (1 - term) * best, "forgot the discount gamma."),
                (rewards + gamma * (1 - term) * next_q.mean(axis=1),
                 "averaged over the actions; the target takes the best next action, max_a' Q(s', a')."),
                (rewards + gamma * (1 - term) * next_q.max(),
                 "took one max over the whole batch; each transition's target takes the max of its own row "
                 "(axis=1)."),
            ],
            "y",
        )
        expect_close(got, want, "y", hint="y = r + gamma (1 - terminated) max over actions of next_q_values.")
