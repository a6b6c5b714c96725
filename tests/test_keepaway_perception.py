"""Keepaway perception: the server's quantisation, a player's world model and the environment's switch."""

import bisect
import math

import numpy as np
import pytest

from course_lib.envs.keepaway import HandCoded, KeepawayEnv, hold_times
from course_lib.envs.keepaway.perception import (
    HEAR_MAX,
    SAY_MSG_SIZE,
    Message,
    WorldModel,
    WorldModels,
    encode_pair,
    quantize,
    seen_distance,
    seen_distance_steps,
)
from course_lib.envs.keepaway.physics import KICK, NO_COMMAND, ServerParams, Simulator

P = ServerParams()


def placed(positions, ball=(50.0, 50.0), ball_vel=(0.0, 0.0)):
    sim = Simulator(len(positions), P, False, np.random.default_rng(0))
    for i, (x, y) in enumerate(positions):
        sim.place_player(i, x, y, 0.0)
    sim.place_ball(*ball, *ball_vel)
    return sim


@pytest.mark.parametrize("d, expected", [
    (7.3, 7.4),     # ln 7.3 = 1.988 -> 2.0 -> e^2.0 = 7.389 -> 7.4
    (10.0, 10.0),   # ln 10 = 2.303 -> 2.3 -> e^2.3 = 9.974 -> 10.0
    (15.0, 14.9),   # ln 15 = 2.708 -> 2.7 -> e^2.7 = 14.880 -> 14.9
    (0.5, 0.5),     # ln 0.5 = -0.693 -> -0.7 -> e^-0.7 = 0.497 -> 0.5
    (21.0, 20.1),   # ln 21 = 3.045 -> 3.0 -> e^3.0 = 20.086 -> 20.1
])
def test_seen_distance_against_hand_computations(d, expected):
    assert seen_distance(d, 0.1) == pytest.approx(expected)
    assert seen_distance(d, 0.0) == d


@pytest.mark.parametrize("q", [0.1, 0.01])
def test_the_step_table_gives_the_seen_distance_bit_for_bit(q):
    # what a see uses: the step of the squared distance, from a table, equal to the formula for every double
    # (random distances, every threshold and its neighbouring doubles), NaN outside the table's range
    thresholds, distances = seen_distance_steps(q)
    rng = np.random.default_rng(0)
    ds = np.concatenate([rng.uniform(0.001, 299.0, 20000), np.exp(rng.uniform(-6.9, 5.7, 20000))])
    dds = [float(d) ** 2 for d in ds]
    dds += [x for t in thresholds[1:-1] for x in (t, np.nextafter(t, 0.0), np.nextafter(t, np.inf))]
    for dd in dds:
        assert distances[bisect.bisect_right(thresholds, dd)] == seen_distance(math.sqrt(dd), q), dd
    assert math.isnan(distances[bisect.bisect_right(thresholds, 1e-8)])
    assert math.isnan(distances[bisect.bisect_right(thresholds, 400.0 ** 2)])


def test_quantize_rounds_to_the_step():
    assert quantize(0.031, 0.02) == pytest.approx(0.04)
    assert quantize(-0.029, 0.02) == pytest.approx(-0.02)
    assert quantize(12.34, 0.1) == pytest.approx(12.3)


def test_a_see_reports_quantised_positions_and_velocities():
    # owner at the origin facing +x; a player 7.3 m ahead; the ball 5 m ahead rolling away at 0.31 m/cycle
    sim = placed([(0.0, 0.0), (7.3, 0.0)], ball=(5.0, 0.0), ball_vel=(0.31, 0.0))
    model = WorldModel(0, sim, 1, quantize_step=0.1)
    assert (model.px[1], model.py[1]) == pytest.approx((7.4, 0.0))
    assert (model.bx, model.by) == pytest.approx((5.0, 0.0))   # ln 5 = 1.609 -> 1.6 -> 4.953 -> 5.0
    assert model.bvx == pytest.approx(5.0 * 0.06)               # 0.31 / 5 = 0.062 -> 0.06, times d' = 5.0
    assert model.bvy == pytest.approx(0.0, abs=1e-12)
    assert (model.px[0], model.py[0]) == (0.0, 0.0)             # the owner knows itself exactly


def test_directions_are_rounded_to_whole_degrees():
    a = math.radians(30.4)
    sim = placed([(0.0, 0.0), (10.0 * math.cos(a), 10.0 * math.sin(a))])
    model = WorldModel(0, sim, 1, quantize_step=0.0)
    assert math.degrees(math.atan2(model.py[1], model.px[1])) == pytest.approx(30.0)
    assert math.hypot(model.px[1], model.py[1]) == pytest.approx(10.0)


def test_a_ball_seen_at_an_opponents_feet_has_no_velocity():
    # the framework's calculateStateBall: a ball seen within an opponent's kicking distance (1.085 m), and not
    # within the owner's, gets velocity 0; near a teammate, or at the owner's own feet, it keeps the seen one.
    # Owner 0 is a keeper at the origin, 1 a teammate keeper, 2 the taker; the ball rolls along +x at 0.3 m/cycle.
    near_taker = placed([(0.0, 0.0), (0.0, 8.0), (6.0, 0.0)], ball=(5.0, 0.0), ball_vel=(0.3, 0.0))
    model = WorldModel(0, near_taker, 2, quantize_step=0.0)
    assert (model.bx, model.bvx, model.bvy) == (pytest.approx(5.0), 0.0, 0.0)   # 1.0 m from the taker
    near_teammate = placed([(0.0, 0.0), (6.0, 0.0), (0.0, 8.0)], ball=(5.0, 0.0), ball_vel=(0.3, 0.0))
    model = WorldModel(0, near_teammate, 2, quantize_step=0.0)
    assert model.bvx == pytest.approx(0.3)                                       # 0.3 / 5 = 0.06, a whole step
    at_own_feet = placed([(0.0, 0.0), (0.0, 8.0), (1.5, 0.0)], ball=(0.6, 0.0), ball_vel=(0.3, 0.0))
    model = WorldModel(0, at_own_feet, 2, quantize_step=0.0)
    assert model.bvx == pytest.approx(0.3)                                       # 0.3 / 0.6 = 0.5, a whole step
    taker = WorldModel(2, near_taker, 2, quantize_step=0.0)   # the taker's own model: keepers are its opponents
    assert taker.bvx == pytest.approx(0.3)                     # at its own feet (1.0 m), 5 m from any keeper


def test_sees_arrive_two_cycles_in_three_and_prediction_fills_the_gaps():
    # the ball rolls straight away from the owner: a see reports its position exactly (direction 0, q = 0)
    sim = placed([(0.0, 0.0), (5.0, 5.0)], ball=(2.0, 0.0), ball_vel=(0.5, 0.0))
    model = WorldModel(0, sim, 1, quantize_step=0.0, sense_step=1.5, phase=0.0)
    sees = 0
    for _ in range(30):
        x, v = model.bx, model.bvx
        sim.execute([NO_COMMAND, NO_COMMAND])
        before = model.last_see
        model.update(NO_COMMAND)
        assert model.cycle == sim.cycle
        if model.last_see != before:
            sees += 1
            assert model.bx == pytest.approx(sim.bx)
        else:  # dead reckoning from the previous estimate
            assert (model.bx, model.bvx) == pytest.approx((x + v, 0.94 * v))
    assert sees == 20


def test_prediction_includes_the_owners_own_kick():
    sim = placed([(0.0, 0.0)], ball=(0.6, 0.0))
    model = WorldModel(0, sim, 1, quantize_step=0.0, sense_step=100.0)   # no see for 100 cycles
    command = (KICK, 80.0, 20.0)
    sim.execute([command])
    model.update(command)
    assert model.last_see == 0
    assert (model.bx, model.by, model.bvx, model.bvy) == pytest.approx((sim.bx, sim.by, sim.bvx, sim.bvy))


def test_prediction_puts_a_ball_that_hit_the_owner_at_its_body():
    sim = placed([(0.0, 0.0)], ball=(-1.0, 0.0), ball_vel=(0.8, 0.0))
    model = WorldModel(0, sim, 1, quantize_step=0.0, sense_step=100.0)   # no see for 100 cycles
    sim.execute([NO_COMMAND])
    assert sim.ball_collision == [True]
    model.update(NO_COMMAND)
    # the server: ball at -0.2 and player at 0 overlap; each goes 0.385 / 2 from the midpoint -0.1, so the
    # player is at 0.0925 and the ball at 0.0925 - 0.385, moving at -0.1 * 0.94 * 0.8; the model, told of the
    # collision, puts the ball at the body on the side it came from, with the bounced velocity
    assert (model.bx, model.by) == (pytest.approx(0.0925 - 0.385), pytest.approx(0.0))
    assert model.bvx == pytest.approx(-0.1 * 0.94 * 0.8)
    assert (model.bx, model.bvx) == (pytest.approx(sim.bx), pytest.approx(sim.bvx))
    sim.execute([NO_COMMAND])  # no collision now: plain dead reckoning again
    model.update(NO_COMMAND)
    assert sim.ball_collision == [False]
    assert model.bx == pytest.approx(0.0925 - 0.385 - 0.1 * 0.94 * 0.8)


def test_prediction_stops_a_ball_that_reaches_an_opponent():
    # the framework's updateDynamicObjectForNextCycle: a predicted ball within kicking distance (1.085 m) of the
    # opponent nearest to it keeps its position but loses its velocity ("opp has it"); a teammate does not stop it.
    # Player 0 owns the model (a keeper 10 m from the ball, everything seen along whole degrees, the ball's
    # distance change -0.06 per metre a multiple of the 0.02 step), 1 is a teammate keeper, 2 the taker.
    sim = placed([(-8.5, 0.0), (-8.5, 5.0), (0.0, 0.0)], ball=(1.5, 0.0), ball_vel=(-0.6, 0.0))
    model = WorldModel(0, sim, 2, quantize_step=0.0, sense_step=100.0)   # no see for 100 cycles
    sim.execute([NO_COMMAND] * 3)
    model.update(NO_COMMAND)
    assert (model.bx, model.bvx, model.bvy) == (pytest.approx(0.9), 0.0, 0.0)  # 0.9 m from the taker < 1.085 m
    sim = placed([(-8.5, 0.0), (-2.0, 0.0), (3.0, 0.0)], ball=(1.5, 0.0), ball_vel=(-0.6, 0.0))
    model = WorldModel(0, sim, 2, quantize_step=0.0, sense_step=100.0)
    sim.execute([NO_COMMAND] * 3)
    model.update(NO_COMMAND)   # at 0.9 the ball is 2.1 m from the taker (and 2.9 m from the teammate): it rolls on
    assert (model.bx, model.bvx) == (pytest.approx(0.9), pytest.approx(-0.6 * 0.94))


def test_world_model_differs_from_truth_with_noise_and_is_the_truth_without():
    env = KeepawayEnv(world_models=True)
    env.reset(seed=3)
    sim = env._sim
    for _ in range(3):
        env.step(1)
    errors = [math.hypot(m.px[j] - sim.px[j], m.py[j] - sim.py[j]) for m in env._models for j in range(sim.n)]
    assert max(errors) > 0.05 and min(errors) == 0.0  # others are seen with noise, the owner exactly
    quiet = KeepawayEnv(noise=False, world_models=True)
    quiet.reset(seed=3)
    assert quiet._models == [] and all(s.world is quiet._sim for s in quiet._skills)
    assert KeepawayEnv().world_models   # the players' world models are the default perception
    true_world = KeepawayEnv(world_models=False)
    true_world.reset(seed=3)
    assert true_world._models == [] and all(s.world is true_world._sim for s in true_world._skills)


def test_bad_perception_arguments_are_rejected():
    sim = placed([(0.0, 0.0)])
    with pytest.raises(ValueError, match="sense_step"):
        WorldModel(0, sim, 1, sense_step=0.5)
    with pytest.raises(ValueError, match="owner"):
        WorldModel(3, sim, 1)
    with pytest.raises(ValueError, match="sense_step"):
        KeepawayEnv(sense_step=0.0)


def test_world_model_episodes_are_seeded_and_short_runs_work():
    env = KeepawayEnv(world_models=True)
    a, ca = hold_times(env, HandCoded.for_env(env), 3, seed=21)
    b, cb = hold_times(env, HandCoded.for_env(env), 3, seed=21)
    np.testing.assert_array_equal(a, b)
    assert list(ca) == list(cb) and set(ca) <= {"o", "t"} and (a > 0).all()


def test_the_say_message_code_truncates_to_73_cells():
    # (0 + 53) / 106 * 73 = 36.5 -> cell 36; (0.5 + 34) / 68 * 73 = 37.04 -> 37
    assert encode_pair(0.0, 0.5, 53.0, 34.0) == pytest.approx((-53.0 + 36 * 106.0 / 73, -34.0 + 37 * 68.0 / 73))
    assert encode_pair(1.0, -1.0, 2.7, 2.7)[0] == pytest.approx(-2.7 + 50 * 5.4 / 73)   # 3.7 / 5.4 * 73 = 50.02
    assert encode_pair(99.0, -99.0, 53.0, 34.0) == (pytest.approx(-53.0 + 72 * 106.0 / 73), -34.0)  # clamped


def test_a_heard_pass_updates_a_teammates_ball_model():
    # keeper 0 passes along +x to keeper 1, 15 m away, whose own model sees nothing new for 100 cycles
    sim = placed([(0.0, 0.0), (15.0, 0.0), (5.0, 8.0)], ball=(0.6, 0.0))
    passer, receiver = WorldModel(0, sim, 2, 0.0), WorldModel(1, sim, 2, 0.0, sense_step=100.0)
    kick = (KICK, 100.0, 0.0)
    message = passer.say(kick)
    assert message.ball[4] == 0 and message.size <= SAY_MSG_SIZE   # the ball as it leaves: age 0
    sim.execute([kick, NO_COMMAND, NO_COMMAND])
    passer.update(kick)
    receiver.update(NO_COMMAND)
    assert receiver.bvx == 0.0                                          # dead reckoning missed the kick
    receiver.hear(message)
    rate = P.kick_power_rate * (1 - 0.25 * (0.6 - 0.385) / 0.7)         # kick rate at 0.6 m, straight ahead
    assert receiver.bvx == pytest.approx(encode_pair(100 * rate * 0.94, 0.0, 2.7, 2.7)[0])
    assert (receiver.bx, receiver.by) == pytest.approx(encode_pair(0.6 + 100 * rate, 0.0, 53.0, 34.0))
    assert abs(receiver.bvx - sim.bvx) < 5.4 / 73 + 1e-9                # within one cell of the truth


def test_heard_information_yields_to_fresher_own_information():
    sim = placed([(0.0, 0.0), (15.0, 0.0), (5.0, 8.0)], ball=(0.6, 0.0))
    passer, receiver = WorldModel(0, sim, 2, 0.0), WorldModel(1, sim, 2, 0.0, sense_step=1.0)
    kick = (KICK, 100.0, 0.0)
    message = passer.say(kick)
    sim.execute([kick, NO_COMMAND, NO_COMMAND])
    receiver.update(NO_COMMAND)                                         # a see this cycle, velocity included
    seen = (receiver.bx, receiver.by, receiver.bvx, receiver.bvy)
    receiver.hear(message)
    assert (receiver.bx, receiver.by, receiver.bvx, receiver.bvy) == seen
    # a ball within 3 m is left to the own sight, however stale
    near = WorldModel(2, placed([(0.0, 0.0), (9.0, 0.0), (1.0, 2.0)], ball=(0.6, 0.0)), 2, 0.0, sense_step=100.0)
    before = (near.bx, near.bvx)
    near.hear(Message(0, ball=(3.0, 0.0, 1.0, 0.0, 0)))
    assert (near.bx, near.bvx) == before


def test_heard_positions_replace_only_older_estimates():
    sim = placed([(0.0, 0.0), (10.0, 0.0), (1.0, 1.0)])
    model = WorldModel(1, sim, 2, 0.0, sense_step=100.0)
    message = Message(0, own=(0.5, 0.5))
    model.hear(message)
    assert (model.px[0], model.py[0]) == pytest.approx((0.0, 0.0))     # seen this cycle: kept
    for _ in range(2):
        sim.execute([NO_COMMAND] * 3)
        model.update(NO_COMMAND)
    model.hear(message)                                                 # two cycles old now: replaced
    assert (model.px[0], model.py[0]) == (0.5, 0.5) and model.seen_at[0] == model.cycle - 1


def test_messages_respect_the_servers_limits(monkeypatch):
    heard = []
    original = WorldModels.update

    def spy(self, commands):
        original(self, commands)
        for m, senders in enumerate(self.heard.tolist()):   # in the environment model m is player m's
            heard.extend((self.sim.cycle, m, s, self.said(s).size) for s in senders if s >= 0)

    monkeypatch.setattr(WorldModels, "update", spy)
    env = KeepawayEnv(world_models=True)
    hold_times(env, HandCoded.for_env(env), 1, seed=4)
    assert heard
    per_cycle = {}
    for cycle, owner, sender, size in heard:
        assert size <= SAY_MSG_SIZE and sender != owner and (sender < 3) == (owner < 3)   # a teammate's message
        per_cycle[cycle, owner] = per_cycle.get((cycle, owner), 0) + 1
    assert max(per_cycle.values()) <= HEAR_MAX
    quiet = KeepawayEnv(world_models=True, communication=False)
    heard.clear()
    hold_times(quiet, HandCoded.for_env(quiet), 1, seed=4)
    assert heard == []
