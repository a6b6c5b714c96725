"""Keepaway physics and referee against hand computations (noise off unless stated)."""

import itertools
import math

import numpy as np
import pytest

from course_lib.envs.keepaway.physics import DASH, KICK, NO_COMMAND, TURN, ServerParams, Simulator
from course_lib.envs.keepaway.region import OUT, TAKEN, Referee

P = ServerParams()


def make_sim(n=1, noise=False, params=P, seed=0):
    sim = Simulator(n, params, noise, np.random.default_rng(seed))
    for i in range(n):
        sim.place_player(i, 10.0 * i, 0.0, 0.0)
    sim.place_ball(50.0, 50.0)
    return sim


def test_kickable_area_is_sum_of_radii_and_margin():
    assert P.kickable_area == pytest.approx(0.3 + 0.085 + 0.7)


def test_kicked_ball_speed_decays_by_ball_decay():
    sim = make_sim()
    sim.place_ball(0.5, 0.0)  # straight ahead, 0.115 m from the player's edge
    sim.execute([(KICK, 50.0, 0.0)])
    rate = 0.027 * (1 - 0.25 * 0.115 / 0.7)
    first = 50.0 * rate
    assert sim.bx == pytest.approx(0.5 + first)
    assert math.hypot(sim.bvx, sim.bvy) == pytest.approx(0.94 * first)
    speeds = []
    for _ in range(5):
        x = sim.bx
        sim.execute([NO_COMMAND])
        speeds.append(sim.bx - x)
    for a, b in itertools.pairwise(speeds):
        assert b / a == pytest.approx(0.94)


@pytest.mark.parametrize("ball_angle_deg, expected_rate", [(0.0, 0.027 * 0.75), (180.0, 0.027 * 0.5)])
def test_kick_power_formula_at_edge_of_kickable_area(ball_angle_deg, expected_rate):
    sim = make_sim()
    d = P.kickable_area  # dist_diff = kickable_margin: the distance term takes 25 %
    a = math.radians(ball_angle_deg)
    sim.place_ball(d * math.cos(a), d * math.sin(a))
    assert sim.kick_rate(0) == pytest.approx(expected_rate)
    sim.execute([(KICK, 100.0, 90.0)])  # kick sideways (body direction + 90 deg)
    speed_after_move = math.hypot(sim.bvx, sim.bvy) / 0.94
    assert speed_after_move == pytest.approx(100.0 * expected_rate)
    assert math.atan2(sim.bvy, sim.bvx) == pytest.approx(math.pi / 2)


def test_kick_out_of_range_does_nothing_and_acceleration_is_capped():
    sim = make_sim()
    sim.place_ball(P.kickable_area + 0.01, 0.0)
    sim.execute([(KICK, 100.0, 0.0)])
    assert (sim.bvx, sim.bvy) == (0.0, 0.0)
    capped = ServerParams(ball_accel_max=1.0)
    sim = make_sim(params=capped)
    sim.place_ball(0.4, 0.0)
    sim.execute([(KICK, 100.0, 0.0)])
    assert math.hypot(sim.bvx, sim.bvy) == pytest.approx(0.94 * 1.0)


def test_dash_acceleration_and_speed_cap():
    sim = make_sim()
    sim.execute([(DASH, 100.0, 0.0)])
    assert sim.px[0] == pytest.approx(0.6)  # 100 * 0.006 * effort 1
    assert sim.vx[0] == pytest.approx(0.4 * 0.6)
    sim.execute([(DASH, 100.0, 0.0)])
    assert sim.px[0] == pytest.approx(0.6 + 0.84)  # u = 0.24 + 0.6
    for _ in range(30):
        sim.execute([(DASH, 100.0, 0.0)])
    x = sim.px[0]
    sim.execute([(DASH, 100.0, 0.0)])
    assert sim.px[0] - x == pytest.approx(1.0, abs=1e-6)  # fixed point u = 0.4 u + 0.6 = 1.0
    slow = make_sim(params=ServerParams(player_speed_max=0.7))
    for _ in range(10):
        slow.execute([(DASH, 100.0, 0.0)])
    x = slow.px[0]
    slow.execute([(DASH, 100.0, 0.0)])
    assert slow.px[0] - x == pytest.approx(0.7)


def test_defaults_are_rcssserver_15_2_2_with_the_keepaway_framework_stamina():
    assert (P.player_speed_max, P.stamina_max, P.extra_stamina, P.kick_rand) == (1.05, 8000.0, 50.0, 0.1)
    assert (P.stamina_inc_max, P.stamina_capacity) == (3500.0, 130600.0)


def test_dash_costs_stamina_and_stamina_recovers():
    server_default = ServerParams(stamina_inc_max=45.0)  # the server's own recovery, to see the cost
    sim = make_sim(params=server_default)
    sim.execute([(DASH, 100.0, 0.0)])
    assert sim.stamina[0] == pytest.approx(8000.0 - 100.0 + 45.0)
    sim.execute([(DASH, -50.0, 0.0)])  # backwards costs twice the power
    assert sim.stamina[0] == pytest.approx(7945.0 - 100.0 + 45.0)
    keepaway = make_sim()
    keepaway.execute([(DASH, 100.0, 0.0)])
    assert keepaway.stamina[0] == 8000.0  # 3500 per cycle: a dash's cost comes straight back


def test_dash_with_little_stamina_spends_extra_stamina_and_tires():
    sim = make_sim(params=ServerParams(stamina_inc_max=45.0))
    sim.stamina[0] = 30.0
    sim.execute([(DASH, 100.0, 0.0)])
    # power_need = min(100, 30 + extra_stamina 50) = 80: the dash accelerates by 80 * 0.006 and empties stamina
    assert sim.px[0] == pytest.approx(80.0 * 0.006)
    # stamina 0 is below both thresholds (0.3 * 8000): recovery and effort fall, then 45 * recovery comes back
    assert sim.recovery[0] == pytest.approx(1.0 - 0.002)
    assert sim.effort[0] == pytest.approx(1.0 - 0.005)
    assert sim.stamina[0] == pytest.approx(45.0 * 0.998)
    sim.stamina[0] = 10.0
    sim.execute([(DASH, -100.0, 0.0)])  # backwards: need min(200, 60) = 60, so power -30
    assert sim.vx[0] == pytest.approx(0.4 * (0.4 * 80.0 * 0.006 - 30.0 * 0.006 * 0.995))


def test_stamina_capacity_limits_what_comes_back():
    sim = make_sim(params=ServerParams(stamina_capacity=30.0))
    sim.execute([(DASH, 100.0, 0.0)])
    assert (sim.stamina[0], sim.capacity[0]) == (pytest.approx(7900.0 + 30.0), 0.0)
    sim.execute([(DASH, 100.0, 0.0)])
    assert sim.stamina[0] == pytest.approx(7830.0)
    sim.place_player(0, 0.0, 0.0, 0.0)  # the referee's reset restores stamina and capacity
    assert (sim.stamina[0], sim.capacity[0]) == (8000.0, 30.0)
    unlimited = make_sim(params=ServerParams(stamina_capacity=-1.0, stamina_inc_max=45.0))
    unlimited.execute([(DASH, 100.0, 0.0)])
    assert unlimited.stamina[0] == pytest.approx(7945.0)


def test_turn_at_speed_is_divided_by_inertia():
    sim = make_sim()
    sim.vx[0] = 1.0
    sim.execute([(TURN, 90.0, 0.0)])
    assert math.degrees(sim.body[0]) == pytest.approx(90.0 / (1.0 + 5.0 * 1.0))
    still = make_sim()
    still.execute([(TURN, 250.0, 0.0)])  # moment is clipped to 180
    assert abs(math.degrees(still.body[0])) == pytest.approx(180.0)


def test_player_collision_moves_both_to_contact_and_reverses_velocity():
    sim = make_sim(n=2)
    sim.place_player(1, 0.4, 0.0, 0.0)
    sim.vx[0] = 0.5
    sim.execute([NO_COMMAND, NO_COMMAND])
    # after the move: 0.5 and 0.4, midpoint 0.45; each goes (0.3 + 0.3) / 2 from it
    assert (sim.px[0], sim.px[1]) == (pytest.approx(0.75), pytest.approx(0.15))
    assert sim.vx[0] == pytest.approx(-0.1 * 0.4 * 0.5)


def test_ball_collision_moves_ball_and_player_half_way_each():
    sim = make_sim()
    sim.place_ball(-1.0, 0.0, 0.8, 0.0)
    sim.execute([NO_COMMAND])
    # ball at -0.2 after the move, player at 0: midpoint -0.1, each 0.385 / 2 from it
    assert sim.bx == pytest.approx(-0.1 - 0.1925)
    assert sim.px[0] == pytest.approx(-0.1 + 0.1925)
    assert sim.bvx == pytest.approx(-0.1 * 0.94 * 0.8)


def test_an_object_in_two_collisions_reverses_its_velocity_once():
    sim = make_sim(n=2)
    sim.place_player(1, 0.8, 0.0, 0.0)
    sim.place_ball(0.5, 0.2)
    sim.vx[0] = 0.5  # moves to (0.5, 0): overlaps player 1 (0.3 apart) and the ball (0.2 apart)
    sim.execute([NO_COMMAND, NO_COMMAND])
    assert sim.vx[0] == pytest.approx(-0.1 * 0.4 * 0.5)  # -0.1 once, not (-0.1)^2
    pairs = [((sim.px[0], sim.py[0]), (sim.px[1], sim.py[1]), 0.6), ((sim.px[0], sim.py[0]), (sim.bx, sim.by), 0.385),
             ((sim.px[1], sim.py[1]), (sim.bx, sim.by), 0.385)]
    for a, b, r in pairs:
        assert math.dist(a, b) >= r - 1e-3  # the rounds of averaged moves leave (almost) no overlap


def test_motion_noise_is_polar_as_the_server_draws_it():
    sim = make_sim(noise=True, seed=3)
    sim.place_ball(0.0, 5.0, 2.0, 0.0)
    sim.execute([NO_COMMAND])
    u = np.random.default_rng(3).uniform(-1.0, 1.0, 4096)
    length, direction = 0.5 * (u[0] + 1.0) * 0.05 * 2.0, math.pi * u[1]  # uniform in [0, rand |v|], (-pi, pi]
    assert sim.bx == pytest.approx(2.0 + length * math.cos(direction))
    assert sim.by == pytest.approx(5.0 + length * math.sin(direction))
    again = make_sim(noise=True, seed=3)
    again.place_ball(0.0, 5.0, 2.0, 0.0)
    again.execute([NO_COMMAND])
    assert (again.bx, again.by) == (sim.bx, sim.by)


def test_motion_noise_fills_a_disc():
    sim = make_sim(noise=True, seed=4)
    offsets = []
    for _ in range(2000):
        sim.place_ball(0.0, 5.0, 2.0, 0.0)
        sim.execute([NO_COMMAND])
        offsets.append((sim.bx - 2.0, sim.by - 5.0))
    r = np.hypot(*np.array(offsets).T)
    assert r.max() <= 0.1 + 1e-12
    assert r.max() > 0.099 and abs(r.mean() - 0.05) < 0.003  # length uniform in [0, 0.1]: mean 0.05


def test_kick_noise_follows_the_server_formula():
    sim = make_sim(noise=True, seed=5)
    sim.place_ball(0.5, 0.0)  # straight ahead, 0.115 m from the player's edge, at rest
    sim.execute([(KICK, 50.0, 0.0)])
    u = np.random.default_rng(5).uniform(-1.0, 1.0, 4096)
    accel = 50.0 * 0.027 * (1 - 0.25 * 0.115 / 0.7)
    pos_rate, speed_rate = 0.5 + 0.25 * (0.0 + 0.115 / 0.7), 0.5 + 0.5 * 0.0
    max_rand = 0.1 * 50.0 / 100.0 * (pos_rate + speed_rate)
    length, direction = 0.5 * (u[0] + 1.0) * max_rand, math.pi * u[1]
    ux, uy = accel + length * math.cos(direction), length * math.sin(direction)
    length, direction = 0.5 * (u[2] + 1.0) * 0.05 * math.hypot(ux, uy), math.pi * u[3]  # then the motion noise
    ux, uy = ux + length * math.cos(direction), uy + length * math.sin(direction)
    assert (sim.bx, sim.by) == (pytest.approx(0.5 + ux), pytest.approx(uy))
    assert (sim.bvx, sim.bvy) == (pytest.approx(0.94 * ux), pytest.approx(0.94 * uy))


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="ball_decay"):
        ServerParams(ball_decay=1.5)
    with pytest.raises(ValueError, match="player_size"):
        ServerParams(player_size=0.0)
    with pytest.raises(ValueError, match="kick_rand"):
        ServerParams(kick_rand=-0.1)


# ---------------------------------------------------------------- referee


def make_game(seed=0):
    sim = Simulator(5, P, False, np.random.default_rng(seed))
    ref = Referee(20.0, 20.0, 3, 2, P.kickable_area)
    ref.reset(sim, np.random.default_rng(seed))
    return sim, ref


def test_start_formation():
    for seed in range(20):
        sim, _ = make_game(seed)
        assert (sim.bx, sim.by) == (-6.0, 6.0)
        for j in (3, 4):  # takers in the bottom-left corner square
            assert -10 <= sim.px[j] <= -7 and -10 <= sim.py[j] <= -7
        corners = sorted((math.copysign(1, sim.px[i]), math.copysign(1, sim.py[i])) for i in range(3))
        assert corners == [(-1, 1), (1, -1), (1, 1)]
        for i in range(3):
            assert 7 <= abs(sim.px[i]) <= 10 and 7 <= abs(sim.py[i]) <= 10


def test_ball_out_of_region_ends_with_o():
    sim, ref = make_game()
    assert ref.judge(sim) is None
    sim.place_ball(10.01, 0.0)
    assert ref.judge(sim) == OUT
    sim.place_ball(0.0, -10.0)  # on the line counts as out
    assert ref.judge(sim) == OUT


def test_taker_alone_at_ball_for_four_cycles_ends_with_t():
    sim, ref = make_game()
    sim.place_ball(0.0, 0.0)
    sim.place_player(3, 0.5, 0.0, 0.0)
    for i in (0, 1, 2, 4):
        sim.place_player(i, -8.0 + i, -8.0, 0.0)
    results = [ref.judge(sim) for _ in range(5)]
    assert results == [None, None, None, None, TAKEN]


def test_keeper_alone_at_ball_resets_the_counter():
    sim, ref = make_game()
    sim.place_ball(0.0, 0.0)
    for i in (1, 2, 4):
        sim.place_player(i, -8.0 + i, -8.0, 0.0)
    sim.place_player(0, -5.0, 5.0, 0.0)
    sim.place_player(3, 0.5, 0.0, 0.0)
    for _ in range(3):
        assert ref.judge(sim) is None
    sim.place_player(3, 5.0, 5.0, 0.0)
    sim.place_player(0, -0.5, 0.0, 0.0)
    assert ref.judge(sim) is None and ref.take_time == 0


def test_reset_keeps_body_directions_as_the_server_referee_does():
    sim, ref = make_game(seed=3)
    bodies = [0.1 * i for i in range(5)]
    ref.reset(sim, np.random.default_rng(4), bodies)
    assert sim.body == pytest.approx(bodies)
    fresh, _ = make_game(seed=3)
    assert fresh.body != pytest.approx(bodies)  # a new game: random directions
    with pytest.raises(ValueError, match="5 directions"):
        ref.reset(sim, np.random.default_rng(4), bodies[:3])
