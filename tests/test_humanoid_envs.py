"""course/HumanoidWalkSpeed-v0 and course/HumanoidRace-v0: API, determinism, rewards and terminations."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import course_lib  # noqa: F401  (registers the environments)
from course_lib.envs.humanoid.baseline import GoStraightPolicy
from course_lib.envs.humanoid.race import HumanoidRaceEnv
from course_lib.envs.humanoid.task import HumanoidTaskConfig
from course_lib.envs.humanoid.walk_speed import HumanoidWalkSpeedEnv
from course_lib.envs.humanoid.walking import WalkingParams


@pytest.mark.filterwarnings("ignore:.*(Box action spaces|Box observation space).*")
@pytest.mark.parametrize("env_id", ["course/HumanoidWalkSpeed-v0", "course/HumanoidRace-v0"])
def test_check_env_and_render(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=True)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()


def test_spaces_match_the_thesis():
    walk, race = HumanoidWalkSpeedEnv(), HumanoidRaceEnv()
    assert walk.observation_space.shape == (1,) and walk.action_space.shape == (1,)
    assert race.observation_space.shape == (7,) and race.action_space.shape == (3,)
    assert walk.dt == race.dt == 0.016 and walk.config.horizon == race.config.horizon == 2000
    walk.close()
    race.close()


def _rollout(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    return np.array(out)


def test_same_seed_same_episode_and_envs_share_a_process():
    a, b = HumanoidRaceEnv(), HumanoidRaceEnv()
    actions = [np.array([0.8, 0.1 * np.sin(k / 20), 0.3 * np.cos(k / 30)], dtype=np.float32)
               for k in range(150)]
    first = _rollout(a, actions, seed=3)
    a.reset(seed=99)
    obs, _ = b.reset(seed=3)
    again = [obs]
    for act in actions:  # the other env steps in between: each owns its own pybullet client
        a.step(act)
        obs, *_ = b.step(act)
        again.append(obs)
    np.testing.assert_array_equal(first, np.array(again))
    other = _rollout(a, actions, seed=4)
    assert np.abs(other - first).max() > 1e-4
    a.close()
    b.close()


def test_async_vector_env_steps_each_copy_in_its_subprocess_as_one_env_would():
    actions = np.tile(np.array([[0.5, 0.2, -0.3]], dtype=np.float32), (2, 1))
    vector = gym.make_vec("course/HumanoidRace-v0", num_envs=2, vectorization_mode="async")
    obs, _ = vector.reset(seed=[5, 6])
    rows = [obs]
    for _ in range(40):
        obs, *_ = vector.step(actions)
        rows.append(obs)
    vector.close()
    rows = np.array(rows)
    for i, seed in enumerate((5, 6)):
        single = gym.make("course/HumanoidRace-v0")
        np.testing.assert_array_equal(rows[:, i], _rollout(single, [actions[i]] * 40, seed))
        single.close()


@pytest.mark.parametrize("bad", [np.array([0.5, 0.0]), np.array([np.nan, 0.0, 0.0])])
@pytest.mark.parametrize("strict", [False, True])
def test_malformed_actions_are_rejected(bad, strict):
    env = HumanoidRaceEnv(strict=strict)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must"):
        env.step(bad)
    env.close()


@pytest.mark.parametrize("bad", [np.array([0.9, 0.0, 0.0]), np.array([0.0, 0.0, -1.0])])
def test_strict_rejects_out_of_range_actions(bad):
    env = HumanoidRaceEnv(strict=True)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must lie in .*strict=True"):
        env.step(bad)
    env.close()


def _commands_sent(env, actions):
    """The commands the walking engine received for ``actions``, one per step (from the engine's state)."""
    env.reset(seed=0)
    sent = []
    for a in actions:
        env.step(a)
        sent.append(env.unwrapped.sim.engine.command.copy())
    return np.array(sent)


def test_out_of_range_actions_are_clipped_to_the_limits():
    env = HumanoidRaceEnv()
    wild = [np.array([2.0, -0.5, 3.0]), np.array([-1.0, 0.7, -9.0]), np.array([0.5, 0.1, 0.2])]
    np.testing.assert_allclose(_commands_sent(env, wild), [[0.8, -0.2, 0.8], [-0.3, 0.2, -0.8], [0.5, 0.1, 0.2]])
    env.close()


def test_normalized_actions_map_the_unit_box_onto_the_limits():
    env = gym.make("course/HumanoidRace-v0")  # registered with normalized_actions=True
    race = env.unwrapped
    assert race.normalized_actions and not HumanoidRaceEnv().normalized_actions
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    np.testing.assert_array_equal(env.action_space.high, 1.0)
    actions = [np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0]), np.array([0.0, 0.5, -0.25]),
               np.array([3.0, -2.0, 0.0])]  # the last one is clipped to the box first
    expected = [[-0.3, -0.2, -0.8], [0.8, 0.2, 0.8], [0.25, 0.1, -0.2], [0.8, -0.2, 0.0]]
    np.testing.assert_allclose(_commands_sent(env, actions), expected, atol=1e-7)
    np.testing.assert_allclose(race.action_for([0.8, 0.0, 0.0]), [1.0, 0.0, 0.0], atol=1e-7)
    for command in ([0.25, 0.1, -0.2], [-0.3, 0.05, 0.7]):
        np.testing.assert_allclose(race.command_for(race.action_for(command)), command, atol=1e-6)
    env.close()
    walk = HumanoidWalkSpeedEnv(normalized_actions=True)
    np.testing.assert_allclose(walk.command_for(np.array([0.0])), [0.25])
    walk.close()


def test_go_straight_for_env_speaks_the_env_action_convention():
    env = gym.make("course/HumanoidRace-v0")
    policy = GoStraightPolicy.for_env(env)
    np.testing.assert_allclose(env.unwrapped.command_for(policy.act(np.zeros(7))), [0.8, 0.0, 0.0], atol=1e-6)
    np.testing.assert_array_equal(GoStraightPolicy.for_env(HumanoidRaceEnv()).act(np.zeros(7)),
                                  GoStraightPolicy().act(np.zeros(7)))
    env.close()


@pytest.mark.parametrize("make", [HumanoidRaceEnv, HumanoidWalkSpeedEnv])
def test_observations_have_finite_bounds_and_an_optional_scaling(make):
    plain, scaled = make(), make(scale_observations=True)
    assert np.all(np.isfinite(plain.observation_space.low)) and np.all(np.isfinite(plain.observation_space.high))
    np.testing.assert_array_equal(scaled.observation_space.low, -1.0)
    np.testing.assert_array_equal(scaled.observation_space.high, 1.0)
    action = np.zeros(plain.action_space.shape, dtype=np.float32)
    action[0] = 0.8
    obs, scaled_obs = [plain.reset(seed=1)[0]], [scaled.reset(seed=1)[0]]
    for _ in range(150):
        obs.append(plain.step(action)[0])
        scaled_obs.append(scaled.step(action)[0])
    obs, scaled_obs = np.array(obs, np.float64), np.array(scaled_obs, np.float64)
    assert all(plain.observation_space.contains(o.astype(np.float32)) for o in obs)
    low, high = plain.obs_low, plain.obs_high
    np.testing.assert_allclose(scaled_obs, 2 * (obs - low) / (high - low) - 1, atol=1e-5)
    assert np.abs(scaled_obs).max() <= 1.0 and np.ptp(scaled_obs[:, 0]) > 0.01
    plain.close()
    scaled.close()


def test_observations_are_clipped_to_their_bounds():
    env = HumanoidRaceEnv(track_length=1.0, half_width=0.5)
    env.reset(seed=0)
    state = env.sim.state
    far = type(state)(np.array([50.0, -9.0, 0.5]), 0.0, 0.0, 0.1, np.array([5.0, 0.1, -20.0]))
    np.testing.assert_allclose(env.observation(far), [2.0, -1.5, 0.5, 0.1, 2.0, 0.1, -2 * np.pi], rtol=1e-6)
    env.close()


def test_constructor_rejects_bad_arguments():
    with pytest.raises(ValueError, match="render_mode"):
        HumanoidRaceEnv(render_mode="human")
    with pytest.raises(ValueError, match="track_length"):
        HumanoidRaceEnv(track_length=0.0)
    with pytest.raises(ValueError, match="epsilon"):
        HumanoidWalkSpeedEnv(epsilon=0.0)
    with pytest.raises(TypeError, match="strict must be True or False"):
        HumanoidRaceEnv(strict="yes")


def test_config_fields_are_checked_when_made():
    for bad, match in [({"horizon": 0}, "horizon"), ({"horizon": 20.5}, "horizon"),
                       ({"fall_height": -0.1}, "fall_height"), ({"push_interval": 0}, "push_interval"),
                       ({"push_force": -5.0}, "push_force"),
                       ({"push_duration": float("nan")}, "push_duration"),
                       ({"sim_kwargs": {"substepss": 2}}, "unknown HumanoidSim arguments")]:
        with pytest.raises(ValueError, match=match):
            HumanoidTaskConfig(**bad)
    with pytest.raises(TypeError, match="walking must be None or a WalkingParams"):
        HumanoidTaskConfig(walking={"step_period": 0.3})
    with pytest.raises(TypeError, match="config must be a HumanoidTaskConfig"):
        HumanoidRaceEnv(config={"horizon": 10})


def test_each_task_walks_on_its_default_engine_unless_the_config_names_one():
    """The race walks on the current engine; the warm-up task's v0 on the first version, which its committed
    PPO policies were trained on."""
    assert HumanoidRaceEnv().sim.engine.params == WalkingParams()
    assert HumanoidWalkSpeedEnv(config=HumanoidTaskConfig(horizon=50)).sim.engine.params == \
        WalkingParams.first_version()
    chosen = WalkingParams(step_height=0.05)
    assert HumanoidWalkSpeedEnv(config=HumanoidTaskConfig(walking=chosen)).sim.engine.params is chosen


def test_gym_make_takes_task_arguments_and_a_config():
    kwargs = {"substeps": 2}
    config = HumanoidTaskConfig(horizon=5, sim_kwargs=kwargs)
    kwargs["substeps"] = 7  # the config keeps its own copy
    env = gym.make("course/HumanoidRace-v0", track_length=9.0, config=config)
    race = env.unwrapped
    assert race.track_length == 9.0 and race.config is config and race.sim.substeps == 2
    env.reset(seed=0)
    for steps in range(1, 6):
        *_, terminated, truncated, _ = env.step(np.array([0.3, 0.0, 0.0], dtype=np.float32))
    assert truncated and not terminated and steps == 5
    env.close()


def test_go_straight_follows_the_policy_contract():
    policy = GoStraightPolicy()
    obs = np.zeros(7, dtype=np.float32)
    np.testing.assert_array_equal(policy.act(obs), np.array([0.8, 0.0, 0.0], dtype=np.float32))
    np.testing.assert_array_equal(policy.act(obs, explore=True), policy.act(obs))
    assert policy.batched and policy.act(np.zeros((4, 7))).shape == (4, 3)
    assert GoStraightPolicy(0.5, action_dim=1).act(np.zeros((2, 1))).tolist() == [[0.5], [0.5]]
    training = pytest.importorskip("course_lib.training")
    assert isinstance(policy, training.Policy)


def test_race_reward_terms_are_the_thesis_equation():
    env = HumanoidRaceEnv()
    env.reset(seed=0)
    action = np.array([0.6, 0.1, -0.2], dtype=np.float32)
    for _ in range(120):
        obs, reward, terminated, truncated, info = env.step(action)
    _, y, _, _, vx, vy, vth = obs.astype(np.float64)
    terms = info["reward_terms"]
    assert set(terms) == {"forward", "velocity", "action", "lateral", "finish", "leave", "fall"}
    assert reward == pytest.approx(sum(terms.values()))
    assert terms["forward"] == pytest.approx(vx, rel=1e-5)
    assert terms["velocity"] == pytest.approx(-0.005 * (vth**2 + vy**2), rel=1e-4)
    assert terms["action"] == pytest.approx(-0.05 * float(np.sum(action.astype(np.float64) ** 2)))
    assert terms["lateral"] == pytest.approx(-0.05 * y**2, rel=1e-4)
    assert terms["finish"] == terms["leave"] == terms["fall"] == 0.0
    assert not (terminated or truncated)
    env.close()


def test_race_ends_at_the_finish_line():
    env = HumanoidRaceEnv(track_length=1.0)
    obs, _ = env.reset(seed=0)
    policy = GoStraightPolicy()
    for steps in range(1, 400):
        obs, _, terminated, _, info = env.step(policy.act(obs))
        if terminated:
            break
    assert info["finished"] and not info["left_track"] and obs[0] >= 1.0
    assert info["reward_terms"]["finish"] == 50.0
    env.close()


def test_race_ends_on_leaving_the_track():
    env = HumanoidRaceEnv(half_width=0.3)
    env.reset(seed=0)
    for _ in range(400):
        obs, _, terminated, _, info = env.step(np.array([0.0, 0.2, 0.0], dtype=np.float32))
        if terminated:
            break
    assert info["left_track"] and obs[1] > 0.3 and info["reward_terms"]["leave"] == -10.0
    env.close()


def test_horizon_truncates():
    env = HumanoidWalkSpeedEnv(config=HumanoidTaskConfig(horizon=30))
    env.reset(seed=0)
    for steps in range(1, 31):
        _, _, terminated, truncated, _ = env.step(np.array([0.3], dtype=np.float32))
    assert truncated and not terminated
    env.close()


def test_walk_speed_reward_and_fall_penalty():
    env = HumanoidWalkSpeedEnv()
    env.reset(seed=0)
    rewards, speeds = [], []
    for k in range(600):
        if k == 400:
            env.push((0.0, 300.0, 0.0), 0.1)
        obs, reward, terminated, _, info = env.step(np.array([0.55], dtype=np.float32))
        rewards.append(reward)
        speeds.append(obs[0])
        if terminated:
            break
        assert reward == sum(info["reward_terms"].values()) and set(info["reward_terms"]) == {"speed", "fall"}
    rewards, speeds = np.array(rewards), np.array(speeds)
    close = np.abs(0.5 - speeds[:-1]) < 0.05
    np.testing.assert_array_equal(rewards[:-1], close.astype(float))
    assert info["reward_terms"] == {"speed": 0.0, "fall": -100.0}
    assert close[200:400].mean() > 0.5  # a steady 0.55 m/s command walks at about 0.5 m/s
    assert terminated and info["fell"] and rewards[-1] <= -99.0


def test_random_pushes_option():
    env = HumanoidRaceEnv(config=HumanoidTaskConfig(push_interval=50, push_force=400.0))
    env.reset(seed=0)
    for _ in range(300):
        _, _, terminated, _, info = env.step(np.array([0.4, 0.0, 0.0], dtype=np.float32))
        if terminated:
            break
    assert terminated and info["fell"]
    env.close()
