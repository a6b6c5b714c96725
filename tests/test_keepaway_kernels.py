"""Keepaway's compiled kernels: CPython's float arithmetic bit for bit, the ball prediction of several views in one
call, and world models restarted for a new episode as if new."""

import math

import numpy as np
import pytest

from course_lib.envs.keepaway import KeepawayEnv
from course_lib.envs.keepaway.float_kernels import hypot, square
from course_lib.envs.keepaway.perception import WorldModels
from course_lib.envs.keepaway.physics import ServerParams, Simulator, World
from course_lib.envs.keepaway.prediction import INTERCEPT_HORIZON, BallPrediction


def random_doubles(rng, n):
    """Doubles of both signs over many magnitudes, with zeros and exact halves among them."""
    x = rng.normal(size=n) * 10.0 ** rng.uniform(-4, 3, n)
    x[:50] = 0.0
    x[50:100] = np.round(x[50:100] * 4) / 4
    return x


def test_hypot_and_square_are_cpythons_to_the_last_bit():
    rng = np.random.default_rng(0)
    xs, ys = random_doubles(rng, 20_000).tolist(), random_doubles(rng, 20_000).tolist()
    two = np.array([2.0])
    assert [hypot(x, y) for x, y in zip(xs, ys)] == [math.hypot(x, y) for x, y in zip(xs, ys)]
    assert [square(x, two) for x in xs] == [x ** 2 for x in xs]
    assert any(x ** 2 != x * x for x in xs)   # the case square exists for: pow(x, 2) is not always x x


def random_world(rng, n=5):
    world = World(n, ServerParams())
    world.px, world.py = rng.uniform(-10, 10, n).tolist(), rng.uniform(-10, 10, n).tolist()
    world.vx, world.vy = rng.uniform(-0.5, 0.5, n).tolist(), rng.uniform(-0.5, 0.5, n).tolist()
    world.body = rng.uniform(-math.pi, math.pi, n).tolist()
    world.bx, world.by = rng.uniform(-10, 10, 2).tolist()
    # up to 3.7 m/cycle: some balls are faster than the interception search's table of bounds
    world.bvx, world.bvy = rng.uniform(-2.6, 2.6, 2).tolist() if rng.uniform() < 0.8 else (0.0, 0.0)
    return world


@pytest.mark.parametrize("seed", range(40))
def test_fastest_is_the_earliest_interception_and_the_nearest_on_a_tie(seed):
    rng = np.random.default_rng(seed)
    world = random_world(rng)
    if seed % 4 == 0:   # a keeper at the ball
        world.px[1], world.py[1] = world.bx + 0.5, world.by
    prediction = BallPrediction(world, 3)
    for team in (range(3), range(3, 5)):
        dist = [math.hypot(world.bx - world.px[i], world.by - world.py[i]) for i in team]
        if min(dist) <= world.p.kickable_area:
            expected = (team[dist.index(min(dist))], 0)
        else:
            keys = [(prediction.intercept(i)[0], d, i) for i, d in zip(team, dist)]
            t, _, i = min(keys)
            expected = (i, t)
        assert prediction.fastest(team) == expected
        assert all(0 <= prediction.intercept(i)[0] <= INTERCEPT_HORIZON for i in team)


def test_a_world_models_prediction_is_the_one_its_own_view_gives():
    env = KeepawayEnv()
    env.reset(seed=5)
    for _ in range(3):
        if env.step(0)[2]:
            break
    for i, model in enumerate(env._models):
        copy = World(model.n, model.p)   # the same view, predicted on its own
        for name in ("px", "py", "vx", "vy", "body", "bx", "by", "bvx", "bvy", "cycle"):
            setattr(copy, name, getattr(model, name))
        alone, together = BallPrediction(copy, 3), BallPrediction(model, 3)
        team = range(3) if i < 3 else range(3, 5)
        assert [alone.intercept(j) for j in team] == [together.intercept(j) for j in team]
        assert alone.fastest(team) == together.fastest(team) and alone.ball_dist == together.ball_dist
        other = range(3, 5) if i < 3 else range(3)
        with pytest.raises(ValueError, match="own world model"):
            together.fastest(other)
        with pytest.raises(ValueError, match="own world model"):
            together.intercept(other[0])
    with pytest.raises(ValueError, match="keepers"):
        alone.fastest(range(1, 3))


def placed_simulator():
    sim = Simulator(5, ServerParams(), True, np.random.default_rng(9))
    for i, (x, y) in enumerate([(-8, 8), (8, 8), (8, -8), (-9, -9), (-7, -9)]):
        sim.place_player(i, x, y, 0.4 * i)
    sim.place_ball(-6.0, 6.0)
    return sim


def test_restarted_world_models_equal_new_ones():
    phases = [0.1, 0.5, 0.9, 0.3, 0.7]
    used = WorldModels(placed_simulator(), 3, range(5), phases, communication=True)
    for _ in range(7):   # some cycles of play, then a new episode
        used.sim.execute([(1, 60.0, 0.0)] * 5)
        used.update([(1, 60.0, 0.0)] * 5)
    used.start(placed_simulator(), phases)
    new = WorldModels(placed_simulator(), 3, range(5), phases, communication=True)
    for a, b in zip(used._arrays, new._arrays):
        np.testing.assert_array_equal(a, b)
    assert [(v.px, v.bx, v.predicted) for v in used.views] == [(v.px, v.bx, v.predicted) for v in new.views]
    with pytest.raises(ValueError, match="players"):
        used.start(Simulator(4, ServerParams(), True, np.random.default_rng(0)), phases)


@pytest.mark.parametrize("q", [0.0, 0.1, 0.3])
def test_objects_within_surely_near_are_seen_within_vel_far(q):
    """far_draws skips quantising objects up to surely_near(q): each of them is seen within VEL_FAR, and the bound
    is tight enough to matter (within 10% of the distance where seen distances first pass VEL_FAR)."""
    from course_lib.envs.keepaway.perception import seen_distance
    from course_lib.envs.keepaway.perception_kernels import VEL_FAR, surely_near

    near = surely_near(q)
    dd = np.linspace(0.0, near, 20_001).tolist()
    assert max(seen_distance(math.sqrt(d), q) for d in dd) <= VEL_FAR
    beyond = np.linspace(near, 1.3 * near, 20_001).tolist()
    first_far = next(d for d in beyond if seen_distance(math.sqrt(d), q) > VEL_FAR)
    assert math.sqrt(first_far / near) < 1.1
