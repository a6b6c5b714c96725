"""The walking humanoid in pybullet: it stands, walks, turns, side-steps, and falls when it should.

Falls are measured by the physics: the torso's height (its centre of mass, 0.59 m when standing) and its tilt.
"""

import math

import numpy as np
import pytest

from course_lib.envs.humanoid.sim import HumanoidSim
from course_lib.envs.humanoid.walking import WalkingEngine, WalkingParams


def _walk(schedule, seed=0, walking=None, push=None, walk=True):
    """Run (command, steps) pairs; return per-step arrays of torso position, tilt, yaw and engine velocity."""
    sim = HumanoidSim(walking)
    s = sim.reset(seed=seed, walk=walk)
    rows = []
    for command, steps in schedule:
        for _ in range(steps):
            if push is not None and len(rows) == push[0]:
                sim.push(push[1], push[2])
            s = sim.step(command)
            rows.append([*s.position, s.tilt, s.yaw, sim.engine.velocity[0]])
    sim.close()
    return np.array(rows)


def _upright(log):
    return log[:, 2].min() > 0.5 and log[:, 3].max() < 0.3


def test_stands_still():
    log = _walk([((0.0, 0.0, 0.0), 300)], walk=False)
    assert _upright(log)
    assert np.abs(log[:, :2] - log[0, :2]).max() < 0.02


def test_walks_in_place_at_zero_command():
    log = _walk([((0.0, 0.0, 0.0), 400)])
    assert _upright(log)
    assert np.hypot(log[-1, 0], log[-1, 1]) < 0.3


def test_walks_straight_at_max_command_for_a_whole_episode():
    """2000 steps at u = (0.8, 0, 0): no fall, and the torso's path is within 10 % of what the command
    implies.

    The implied distance integrates the engine's walking velocity, i.e. the command after the documented
    acceleration bound (0.6 m/s^2) and the standing first step; it is about 24.9 m.
    """
    log = _walk([((0.8, 0.0, 0.0), 2000)])
    assert _upright(log)
    implied = log[:, 5].sum() * 0.016
    path = np.sum(np.hypot(np.diff(log[:, 0]), np.diff(log[:, 1])))
    assert implied > 24.0
    assert abs(path - implied) < 0.10 * implied, (path, implied)
    assert log[-1, 0] > 18.0  # the race's finish line is well inside one episode at top speed


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_turns_in_the_commanded_direction(sign):
    log = _walk([((0.3, 0.0, sign * 0.5), 400)])
    assert _upright(log)
    yaw = np.unwrap(log[:, 4])
    assert sign * yaw[-1] > 1.5  # commanded 0.5 rad/s for 6.4 s (less the ramp): about 2.6 rad


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_side_steps_in_the_commanded_direction(sign):
    log = _walk([((0.0, sign * 0.2, 0.0), 400)])
    assert _upright(log)
    assert sign * log[-1, 1] > 0.6  # commanded 0.2 m/s for 6.4 s (less the ramp): about 1 m
    assert abs(log[-1, 0]) < 0.3


def test_a_strong_push_knocks_it_over():
    log = _walk([((0.4, 0.0, 0.0), 300)], push=(100, (0.0, 300.0, 0.0), 0.1))
    assert _upright(log[:100])
    assert log[:, 2].min() < 0.35 and log[:, 3].max() > 0.8


FLIPS = [((0.8, 0.2, 0.8), 31), ((-0.3, -0.2, -0.8), 31)] * 8  # opposite extreme commands every 0.5 s


def test_abrupt_extreme_command_changes_knock_the_first_engine_over_without_the_acceleration_bound():
    """The first engine decided each footstep at the last moment: abrupt flips without the bound made it fall."""
    log = _walk(FLIPS, walking=WalkingParams.first_version(max_accel=(math.inf,) * 3))
    assert log[:, 2].min() < 0.35 and log[:, 3].max() > 0.8


def test_footsteps_planned_a_step_ahead_survive_abrupt_extreme_command_changes():
    log = _walk(FLIPS, walking=WalkingParams(max_accel=(math.inf,) * 3))
    assert _upright(log)


def _noisy_walk(walking, seed, steps):
    """u = clip((0.8, 0, 0) + 0.73 z), z ~ N(0, I) anew every step: the lowest torso height reached."""
    sim = HumanoidSim(walking)
    sim.reset(seed=seed)
    rng, low, high = np.random.default_rng(seed), *np.array(sim.engine.params.limits).T
    lowest = min(sim.step(np.clip((0.8, 0.0, 0.0) + 0.73 * rng.normal(size=3), low, high)).position[2]
                 for _ in range(steps))
    sim.close()
    return lowest


def test_noisy_commands_that_felled_the_first_engine_do_not_fell_the_current_one():
    assert _noisy_walk(WalkingParams.first_version(), seed=0, steps=300) < 0.35
    assert _noisy_walk(WalkingParams(), seed=0, steps=300) > 0.5


@pytest.mark.parametrize("plan_ahead", [True, False])
def test_planned_footsteps_come_true_when_planned_a_step_ahead(plan_ahead):
    """The preview controller plans the CoM on footsteps ahead; with ``plan_ahead`` each one lands where it was
    planned a step earlier, whatever the command does meanwhile (without it, a changed command moves it)."""
    engine = WalkingEngine(WalkingParams(foot_noise=(0.0, 0.0, 0.0), asymmetry=(0.0, 0.0, 0.0),
                                         plan_ahead=plan_ahead, command_mean=False))  # the latest command's effect
    engine.reset(np.random.default_rng(0))
    engine.start()
    rng = np.random.default_rng(1)
    misses, planned, index = [], None, engine.step_index
    for _ in range(400):
        engine.step(rng.uniform((-0.3, -0.2, -0.8), (0.8, 0.2, 0.8)))
        if engine.step_index != index and planned is not None and engine.step_index > 2:
            misses.append(np.abs(engine.swing_target[:2] - planned).max())
        index, planned = engine.step_index, engine._plan_zmp_points(4)[3]
    assert len(misses) > 20
    if plan_ahead:
        assert max(misses) < 1e-12
    else:
        assert max(misses) > 0.01


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_yaw_slip_is_corrected_while_side_stepping(sign):
    """Without placement noise only the physics turns the robot: the first engine let the stance foot's slip
    accumulate (about -0.3 rad after 600 steps of u_y = +0.2); the current one steers it back."""
    quiet = {"foot_noise": (0.0, 0.0, 0.0), "asymmetry": (0.0, 0.0, 0.0)}
    log = _walk([((0.0, sign * 0.2, 0.0), 600)], walking=WalkingParams(**quiet))
    assert _upright(log) and abs(np.unwrap(log[:, 4])[-1]) < 0.08
    if sign > 0:
        first = _walk([((0.0, 0.2, 0.0), 600)], walking=WalkingParams.first_version(**quiet))
        assert np.unwrap(first[:, 4])[-1] < -0.2


def test_walking_params_are_checked():
    with pytest.raises(ValueError, match="yaw_slip_gain"):
        WalkingParams(yaw_slip_gain=1.5)


def test_open_loop_walks_differ_between_seeds():
    a = _walk([((0.8, 0.0, 0.0), 600)], seed=1)
    b = _walk([((0.8, 0.0, 0.0), 600)], seed=2)
    assert np.abs(a[-1, :2] - b[-1, :2]).max() > 0.05


def _planned_yaws(command_mean: bool, perturbed: int | None, steps: int = 120) -> list[float]:
    """Yaw of each committed swing target of an engine without noise at full speed, where u_theta = 0.8 at
    control step ``perturbed`` only."""
    engine = WalkingEngine(WalkingParams(foot_noise=(0.0, 0.0, 0.0), asymmetry=(0.0, 0.0, 0.0),
                                         command_mean=command_mean))
    engine.reset(np.random.default_rng(0))
    engine.start()
    yaws, index = [], engine.step_index
    for t in range(steps):
        engine.step((0.8, 0.0, 0.8 if t == perturbed else 0.0))
        if engine.step_index != index:
            yaws.append(engine.swing_target[2])
            index = engine.step_index
    return yaws


@pytest.mark.parametrize("command_mean", [True, False])
def test_each_control_step_counts_with_the_mean_command(command_mean):
    """With ``command_mean`` a one-step command change turns every later footstep, whichever control step of the
    walking step it falls on; with the latest command only the change at a step boundary does."""
    plain = _planned_yaws(command_mean, None)
    turned = [not np.allclose(_planned_yaws(command_mean, t), plain, atol=1e-12) for t in range(64, 80)]
    assert sum(turned) == (16 if command_mean else 1)


def test_the_mean_of_a_constant_command_walks_the_same():
    walks = [_walk([((0.6, -0.1, 0.3), 150)], walking=WalkingParams(command_mean=mean)) for mean in (True, False)]
    np.testing.assert_array_equal(*walks)
