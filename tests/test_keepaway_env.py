"""Keepaway environment, state variables, skills and benchmark policies."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import course_lib  # noqa: F401  (registers course/Keepaway-v2)
from course_lib.envs.keepaway import (
    AlwaysHold,
    HandCoded,
    KeepawayEnv,
    RandomPolicy,
    StateLayout,
    hold_times,
    make_policy,
)
from course_lib.envs.keepaway.perception import seen_distance
from course_lib.envs.keepaway.physics import DASH, KICK, NO_COMMAND, ServerParams, Simulator
from course_lib.envs.keepaway.skills import Skills
from course_lib.envs.keepaway.state import state_variables

P = ServerParams()


def placed(positions, ball=(50.0, 50.0), body=0.0):
    sim = Simulator(len(positions), P, False, np.random.default_rng(0))
    for i, (x, y) in enumerate(positions):
        sim.place_player(i, x, y, body)
    sim.place_ball(*ball)
    return sim


def test_state_variables_of_a_hand_placed_configuration():
    # K1 at (1, -2); relative to K1: K2 (3, 4), K3 (-6, 0), T1 (0, 2), T2 (8, 6); the region's centre is (0, 0)
    ox, oy = 1.0, -2.0
    rel = [(0, 0), (-6, 0), (3, 4), (8, 6), (0, 2)]  # keeper ids 0, 1, 2 then takers 3, 4 (deliberately unsorted)
    sim = placed([(ox + x, oy + y) for x, y in rel])
    obs, order = state_variables(sim, 0, 3, 2, quantize_step=0.0)
    assert order == [0, 2, 1]
    centre = [math.hypot(ox + x, oy + y) for x, y in [(0, 0), (3, 4), (-6, 0), (0, 2), (8, 6)]]
    expected = centre + [5.0, 6.0, 2.0, 10.0, math.sqrt(13.0), math.sqrt(40.0),
                         math.degrees(math.atan2(4, 3)) - math.degrees(math.atan2(6, 8)), 90.0]
    np.testing.assert_allclose(obs, expected, rtol=1e-5)
    assert obs.dtype == np.float32 and obs.shape == (13,)


def test_state_layout_sizes_and_blocks():
    layout = StateLayout(3, 2)
    assert layout.size == 13
    assert (layout.taker_dist, layout.open_dist, layout.open_angle) == (slice(7, 9), slice(9, 11), slice(11, 13))
    assert StateLayout(4, 3).size == 19 and StateLayout(5, 4).size == 25


def test_server_distance_quantisation():
    assert seen_distance(10.0, 0.1) == pytest.approx(10.0)
    assert seen_distance(7.3, 0.1) == pytest.approx(7.4)  # exp(round(ln 7.3 / 0.1) * 0.1) = exp(2.0) = 7.389
    assert seen_distance(7.3, 0.0) == 7.3
    for d in np.linspace(0.5, 28.0, 50):
        assert abs(seen_distance(d, 0.1) / d - 1.0) < 0.051 + 0.05 / d  # half a log step, half a 0.1 m step


def test_one_kick_pass_speed_follows_the_decay():
    sim = placed([(0.0, 0.0)], ball=(0.6, 0.0))
    skills = Skills(sim, 1, 0, 10.0, 10.0, pass_end_speed=1.2)
    command = skills.kick_to(0, 10.6, 0.0, 1.2)
    assert command[0] == KICK
    sim.execute([command])
    assert sim.bx - 0.6 == pytest.approx(1.2 + 10.0 * (1 - 0.94))  # v0 = v_end + distance (1 - decay)
    assert sim.by == pytest.approx(0.0, abs=1e-9)


def test_interception_time_matches_the_simulation():
    sim = placed([(0.0, 0.0)], ball=(5.0, 0.0))
    skills = Skills(sim, 1, 0, 10.0, 10.0)
    t, x, y = skills.intercept(0)
    assert t == 5 and (x, y) == (5.0, 0.0)  # reach after 4 and 5 dashes: 3.35 < 5 - 1.085 <= 4.34
    for cycle in range(1, 6):
        sim.execute([skills.go_to_ball(0)])
        assert sim.kickable(0) == (cycle == 5)


def test_hold_ball_keeps_the_ball_when_alone():
    sim = placed([(0.0, 0.0), (8.0, 8.0)], ball=(0.7, 0.2))
    skills = Skills(sim, 1, 1, 10.0, 10.0)
    for _ in range(50):
        sim.execute([skills.hold_ball(0, 0.7, range(1, 2)), NO_COMMAND])
        assert sim.kickable(0)


def test_one_dash_into_kicking_reach_as_the_framework_intercepts_close():
    r = 0.3 + 0.085 + 0.7 / 6.0   # the framework's target distance from the ball
    behind = placed([(0.0, 0.0)], ball=(-1.5, 0.0))
    # body line points at distance r from the ball: x = -1.5 + r = -0.998 (power -166, capped at -100) or
    # -1.5 - r; the full backward dash ends at -0.6, 0.9 m from the ball: within 0.95 * 1.085
    assert Skills(behind, 1, 0, 10.0, 10.0).dash_into_reach(0) == (DASH, -100.0, 0.0)
    ahead = placed([(0.0, 0.0)], ball=(0.9, 0.3))
    command = Skills(ahead, 1, 0, 10.0, 10.0).dash_into_reach(0)
    along = 0.9 - math.sqrt(r * r - 0.3 ** 2)   # the nearer of the two points
    assert command == (DASH, pytest.approx(along / 0.006), 0.0)
    ahead.execute([command])
    assert ahead.px[0] == pytest.approx(along) and ahead.ball_distance(0) == pytest.approx(r)
    assert Skills(placed([(0.0, 0.0)], ball=(5.0, 0.0)), 1, 0, 10.0, 10.0).dash_into_reach(0) is None


def test_pass_lane_ignores_takers_farther_than_the_target():
    # a lane from (0, 0) to (10, 0); each taker projects onto the segment within the 0.3-per-metre cone
    near = placed([(0.0, 0.0), (9.5, 2.5)])   # |w| = 9.82 < 10: in the lane
    far = placed([(0.0, 0.0), (9.8, 2.9)])    # w.s = 98 <= 100 and 2.9 < 0.3 * 9.8, but |w| = 10.22 > 10
    assert not Skills(near, 1, 1, 10.0, 10.0).lane_is_open(0.0, 0.0, 10.0, 0.0)
    assert Skills(far, 1, 1, 10.0, 10.0).lane_is_open(0.0, 0.0, 10.0, 0.0)


def test_check_env_and_registration():
    env = gym.make("course/Keepaway-v2")
    assert isinstance(env.unwrapped, KeepawayEnv) and env.unwrapped.world_models   # v2: world models by default
    with pytest.raises(gym.error.DeprecatedEnv, match="Keepaway-v2"), \
            pytest.warns(DeprecationWarning, match="upgrading to version `v2`"):   # v1's default was the true world
        gym.make("course/Keepaway-v1")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(KeepawayEnv())


def test_seed_reproduces_an_episode_exactly():
    def run(seed):
        env, policy = KeepawayEnv(), RandomPolicy(3, seed=7)
        obs, info = env.reset(seed=seed)
        trace = [obs]
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy.act(obs))
            trace.append(obs)
            done = terminated or truncated
        return np.array(trace), info

    (a, info_a), (b, info_b) = run(11), run(11)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(info_a.pop("raw_obs"), info_b.pop("raw_obs"))
    assert info_a == info_b
    c, _ = run(12)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_team_rewards_add_up_to_the_hold_time_and_info_is_complete():
    env = KeepawayEnv(smdp="team")
    obs, info = env.reset(seed=5)
    opening = info["hold_time"]  # the cycles before the first keeper reaches the ball earn no reward
    assert info["elapsed"] == 0 and "tau" not in info  # one key for a transition's duration
    assert env.observation_space.contains(obs) and opening > 0
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(1)
        assert reward == pytest.approx(0.1 * info["elapsed"]) and info["elapsed"] >= 1
        assert env.observation_space.contains(obs)
        total += reward
        done = terminated or truncated
    assert terminated and info["end_cause"] in ("o", "t")
    assert total + opening == pytest.approx(info["hold_time"]) and info["hold_time"] == pytest.approx(0.1 * info["cycle"])
    assert sorted(info["keepers"]) == [0, 1, 2] and info["keepers"][0] == info["keeper"]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)


@pytest.mark.parametrize("action", [3, -1, 1.5, "1", True, None])
def test_invalid_actions_are_rejected(action):
    env = KeepawayEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be"):
        env.step(action)


def test_constructor_arguments():
    env = KeepawayEnv(n_keepers=4, region_size=25.0, noise=False, ball_decay=0.9)
    assert env.observation_space.shape == (19,) and env.action_space.n == 4
    assert env.params.ball_decay == 0.9 and env.quantize_step == 0.0
    times, causes = hold_times(env, HandCoded.for_env(env), 2, seed=0)
    assert (times > 0).all() and set(causes) <= {"o", "t"}
    with pytest.raises(TypeError, match="unknown KeepawayEnv arguments"):
        KeepawayEnv(ball_decayy=0.9)
    with pytest.raises(ValueError, match="n_keepers"):
        KeepawayEnv(n_keepers=1)


POLICY_FACTORIES = [lambda env: AlwaysHold(), lambda env: RandomPolicy(3, seed=1), lambda env: HandCoded.for_env(env)]


@pytest.mark.parametrize("policy_factory", POLICY_FACTORIES)
def test_benchmark_policies_smoke(policy_factory):
    env = KeepawayEnv()
    times, causes = hold_times(env, policy_factory(env), 5, seed=100)
    assert times.shape == (5,) and (times >= 0.5).all() and (times < 300).all()
    assert set(causes) <= {"o", "t"}


# hold_times of the hand-written episode loop it had before it went through rollout (issue 33), main 8f77356:
# (policy, world_models, episodes) -> hold times (s) and end causes, make_policy(seed=7), hold_times(seed=5)
PINNED_HOLDS = {
    ("hand_coded", True, 6): ([10.4, 4.3, 14.2, 16.6, 5.6, 4.9], ["t", "t", "o", "o", "o", "t"]),
    ("random", True, 6): ([2.4, 7.4, 5.8, 5.6, 5.4, 6.8], ["t"] * 6),
    ("always_hold", False, 3): ([3.1, 2.8, 3.8], ["o", "t", "t"]),
    ("random", False, 4): ([5.1, 5.2, 5.7, 4.9], ["t"] * 4),
}


@pytest.mark.parametrize("case", list(PINNED_HOLDS))
def test_hold_times_are_those_of_the_hand_written_loop_it_replaced(case):
    name, world_models, episodes = case
    env = KeepawayEnv(world_models=world_models)
    times, causes = hold_times(env, make_policy(name, env, seed=7), episodes, seed=5)
    np.testing.assert_allclose(times, PINNED_HOLDS[case][0], rtol=0, atol=1e-9)
    assert causes.tolist() == PINNED_HOLDS[case][1] and causes.dtype == np.dtype("<U1")


def test_benchmark_policies_follow_the_policy_contract():
    env = KeepawayEnv()
    obs, _ = env.reset(seed=0)
    for policy in (AlwaysHold(), RandomPolicy(3, seed=1), HandCoded.for_env(env)):
        assert policy.act(obs, explore=True) in range(3) and not getattr(policy, "batched", False)
    hand = HandCoded.for_env(env)
    assert hand.act(obs, explore=True) == hand.act(obs)
    a, b = RandomPolicy(3, seed=1), RandomPolicy(3, seed=1)
    first = [a.act(obs) for _ in range(30)]
    a.reset(seed=1)  # a seed restarts the stream...
    assert [a.act(obs) for _ in range(30)] == first
    b.reset()  # ...None keeps it going, as env.reset() does
    assert [b.act(obs) for _ in range(30)] == first
    training = pytest.importorskip("course_lib.training")
    assert all(isinstance(p, training.Policy) for p in (AlwaysHold(), a, hand))


def test_hand_coded_takes_the_environments_scale_and_refuses_the_other_kind_of_observation():
    env = gym.make("course/Keepaway-v2")   # scaled observations, behind wrappers
    obs, info = env.reset(seed=2)
    hand = HandCoded.for_env(env)
    np.testing.assert_array_equal(hand.obs_scale, env.unwrapped.obs_scale)
    assert hand.act(obs) == HandCoded(env.unwrapped.layout).act(info["raw_obs"])   # the same rule on raw values
    assert make_policy("hand_coded", env).act(obs) == hand.act(obs)
    with pytest.raises(ValueError, match="looks scaled.*for_env"):
        HandCoded(env.unwrapped.layout).act(obs)        # built for raw values: it would read metres as ~1 m
    with pytest.raises(ValueError, match="looks raw"):
        hand.act(info["raw_obs"])
    raw_env = KeepawayEnv(scale_obs=False)               # obs_scale all ones: the policy reads raw values
    raw_obs, _ = raw_env.reset(seed=2)
    assert HandCoded.for_env(raw_env).obs_scale is None
    assert HandCoded.for_env(raw_env).act(raw_obs) == hand.act(obs)


def test_hand_coded_rule():
    layout = StateLayout(3, 2)
    policy = HandCoded(layout)
    obs = np.zeros(13, dtype=np.float32)
    obs[layout.taker_dist] = [12.0, 15.0]  # no taker within 10 m: hold
    obs[layout.open_dist] = [10.0, 10.0]
    obs[layout.open_angle] = [60.0, 60.0]
    assert policy.act(obs) == 0
    obs[layout.taker_dist] = [4.0, 15.0]
    obs[layout.open_dist] = [10.0, 12.0]  # scores 4 * 10 + 10 = 50 and 4 * 12 + 50 = 98 > 90: pass to K3
    obs[layout.open_angle] = [10.0, 50.0]
    assert policy.act(obs) == 2
    obs[layout.taker_dist] = [7.0, 15.0]  # a taker at 7 m: the paper's rule (10 m) passes, the framework's (5 m) holds
    assert policy.act(obs) == 2
    assert HandCoded(layout, hold_distance=5.0).act(obs) == 0
    env = KeepawayEnv()
    assert make_policy("hand_coded", env).hold_distance == 10.0
    assert make_policy("hand_coded_5m", env).hold_distance == 5.0
    with pytest.raises(ValueError, match="hold_distance"):
        HandCoded(layout, hold_distance=-1.0)
    with pytest.raises(ValueError, match="hand_coded_5m"):
        make_policy("hand", env)
    obs[layout.open_angle] = [10.0, 30.0]  # best score 78 < 90: hold
    assert policy.act(obs) == 0
    obs[layout.open_angle] = [10.0, 50.0]  # the same rule on scaled observations (env.obs_scale): pass to K3
    scaled = make_policy("hand_coded", env)
    assert scaled.act(obs / env.obs_scale) == policy.act(obs) == 2
    with pytest.raises(ValueError, match="shape"):
        policy.act(np.zeros(12))


def test_render_marks_the_holder():
    env = KeepawayEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8
    yellow = (frame[..., 0] > 200) & (frame[..., 1] > 180) & (frame[..., 2] < 80)
    assert yellow.any()
    assert KeepawayEnv().render() is None


@pytest.mark.parametrize("world_models", [False, True])
def test_positions_are_the_simulators_by_role(world_models):
    env = KeepawayEnv(world_models=world_models)
    with pytest.raises(RuntimeError, match="reset"):
        env.positions()
    policy = RandomPolicy(3, seed=0)
    obs, info = env.reset(seed=3)
    for _ in range(15):
        sim, (keepers, takers, ball) = env._sim, env.positions()
        np.testing.assert_array_equal(keepers, [(sim.px[i], sim.py[i]) for i in info["keepers"]])
        x1, y1 = keepers[0]  # K1
        near, far = sorted((3, 4), key=lambda j: math.hypot(sim.px[j] - x1, sim.py[j] - y1))
        np.testing.assert_array_equal(takers, [(sim.px[near], sim.py[near]), (sim.px[far], sim.py[far])])
        np.testing.assert_array_equal(ball, [sim.bx, sim.by])
        ball += 1.0  # a copy: the simulator's ball does not move
        assert (sim.bx, sim.by) == tuple(env.positions().ball)
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        if terminated or truncated:
            break


def run_recording_holders(env, seed, policy):
    """Play one episode; return each step's (reward, info) and, per keeper, the cycles in which it gave K1's
    command (its decisions and the kicks that follow a pass through), read from the simulator's cycle loop."""
    commands = {k: [] for k in range(env.n_keepers)}
    play_cycle = env._play_cycle

    def recording(holder, command):
        if holder >= 0:
            commands[holder].append(env._cycles)
        return play_cycle(holder, command)

    env._play_cycle = recording
    obs, info = env.reset(seed=seed)
    steps, done = [(0.0, info)], False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy.act(obs))
        steps.append((reward, info))
        done = terminated or truncated
    return steps, commands


@pytest.mark.parametrize("smdp", ["keeper", "team"])
def test_each_keepers_transition_runs_from_its_own_last_action(smdp):
    # the framework's keeperReward: cycles since the keeper's last command as K1 (a pass's follow-through kicks
    # count), for the keeper deciding now; at the end, for every keeper that decided
    env = KeepawayEnv(smdp=smdp)
    steps, commands = run_recording_holders(env, 4, RandomPolicy(3, seed=2))
    assert sum(len(c) for c in commands.values()) > len(steps) - 1  # some passes took more than one kick
    for n, (reward, info) in enumerate(steps[1:], start=1):
        before = [c for c in commands[info["keeper"]] if c < info["cycle"]]
        own = info["cycle"] - before[-1] if before else None
        assert info["keeper_elapsed"] == own
        team = info["cycle"] - steps[n - 1][1]["cycle"]
        assert info["elapsed"] == (team if smdp == "team" else own or 0)
        assert reward == pytest.approx(0.1 * info["elapsed"])
    end = steps[-1][1]
    assert end["final_elapsed"] == [end["cycle"] - c[-1] if c else None for k, c in sorted(commands.items())]
    assert all("final_elapsed" not in info for _, info in steps[:-1])


def test_observations_are_the_raw_state_divided_by_powers_of_two():
    env = KeepawayEnv()
    np.testing.assert_array_equal(env.obs_scale, [16.0] * 5 + [32.0] * 6 + [128.0] * 2)  # 20 m: 14.1, 28.3, 180
    np.testing.assert_array_equal(KeepawayEnv(region_size=15.0).obs_scale, [8.0] * 5 + [16.0] * 6 + [128.0] * 2)
    obs, info = env.reset(seed=1)
    for _ in range(20):
        assert env.observation_space.contains(obs) and np.all(obs < 1.42)
        np.testing.assert_array_equal(obs * env.obs_scale, info["raw_obs"])  # exact: no rounding
        obs, _, terminated, truncated, info = env.step(0)
        if terminated or truncated:
            obs, info = env.reset()
    raw = KeepawayEnv(scale_obs=False)
    obs_raw, info_raw = raw.reset(seed=1)
    np.testing.assert_array_equal(obs_raw, info_raw["raw_obs"])
    np.testing.assert_array_equal(obs_raw, KeepawayEnv().reset(seed=1)[1]["raw_obs"])
    with pytest.raises(ValueError, match="smdp"):
        KeepawayEnv(smdp="agent")
