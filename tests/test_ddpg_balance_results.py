"""The DDPG humanoid-balance result: its maker's pieces on a tiny run, the committed file against its maker,
and the shipped actor replaying the check episode its file records."""

import numpy as np
import pytest

from course_lib.results import ddpg_balance


def test_block_means_by_hand():
    steps, means = ddpg_balance.block_means(np.array([1, 2, 5, 6, 10, 11]), np.array([1.0, 3, 5, 7, 9, 11]), 5)
    assert steps == [5, 10, 15] and means == [3.0, 8.0, 11.0]


def test_a_tiny_run_records_every_curve():
    config = {"critic_learning_starts": 100, "actor_learning_starts": 200, "buffer_size": 1000}
    run = ddpg_balance.run_one(seed=0, steps=400, config=config, eval_every=200, eval_episodes=2)
    assert run["eval_steps"] == [200, 400] and np.shape(run["eval_lengths"]) == (2, 2)
    assert sum(run["episode_lengths"]) <= 400 and run["episode_end_steps"][-1] <= 400
    assert run["critic_loss_steps"] == [5000] and run["check_length"] >= 1 and run["actor_state"]


@pytest.fixture(scope="module")
def results():
    if not ddpg_balance.results_file().exists():
        pytest.skip("ddpg_balance not made yet")
    return ddpg_balance.load()


def test_committed_result_matches_its_maker(results):
    run = results["run"]
    assert results["steps"] == ddpg_balance.STEPS and results["seed"] == ddpg_balance.SEED
    assert run["eval_steps"][-1] == ddpg_balance.STEPS
    assert np.shape(run["eval_lengths"]) == (len(run["eval_steps"]), ddpg_balance.EVAL_EPISODES)
    assert run["train_steps"][-1] == ddpg_balance.STEPS and len(run["train_mean_lengths"]) == len(run["train_steps"])
    base = results["baselines"]
    assert max(base["zero_torque"]["lengths"]) < 60 and min(base["standing_pd"]["lengths"]) == 1000
    assert max(base["standing_pd_with_noise"]["lengths"]) < 1000  # the thesis' noise knocks even the PD over


def test_shipped_actor_replays_its_check_episode(results):
    policy = ddpg_balance.ActorPolicy(ddpg_balance.load_actor())
    length, total = ddpg_balance.play(policy, ddpg_balance.CHECK_SEED)
    assert length == results["run"]["check_length"] and total == pytest.approx(results["run"]["check_return"])


def test_normalised_observations_are_standardised_by_the_exploration_play():
    env_kwargs = {"dt": 0.005, "substeps": 2}
    config = {"noise": "gaussian", "noise_sigma": 0.02}
    mean, std = ddpg_balance.observation_scale(env_kwargs, config, 300, seed=1)
    assert mean.shape == std.shape == (27,) and np.all(std >= ddpg_balance.MIN_STD)
    raw, scaled = ddpg_balance.make_env(env_kwargs), ddpg_balance.make_env(env_kwargs, (mean, std))
    np.testing.assert_allclose(scaled.reset(seed=5)[0], (raw.reset(seed=5)[0] - mean) / std, rtol=1e-5, atol=1e-5)
    again = ddpg_balance.observation_scale(env_kwargs, config, 300, seed=1)  # a seed reproduces the scale
    np.testing.assert_array_equal(again[0], mean)
    run = ddpg_balance.run_one(seed=0, steps=300, eval_every=300, eval_episodes=1,
                               config={**config, "critic_learning_starts": 100, "actor_learning_starts": 200,
                                       "env": env_kwargs, "normalize": 300})
    np.testing.assert_allclose(run["observation_mean"], mean, atol=1e-6)


def test_the_reward_scale_changes_what_the_agent_learns_from_and_not_what_is_measured():
    config = {"critic_learning_starts": 10**4, "actor_learning_starts": 10**4, "buffer_size": 1000}  # no learning
    plain = ddpg_balance.run_one(seed=3, steps=200, config=config, eval_every=200, eval_episodes=1)
    scaled = ddpg_balance.run_one(seed=3, steps=200, config={**config, "reward_scale": 10.0}, eval_every=200,
                                  eval_episodes=1)
    assert scaled["episode_lengths"] == plain["episode_lengths"]  # the same play: nothing learned yet
    np.testing.assert_allclose(scaled["episode_returns"], 10 * np.array(plain["episode_returns"]), atol=1e-3)
    assert scaled["eval_returns"] == plain["eval_returns"] and scaled["check_return"] == plain["check_return"]
    assert scaled["check_g0"] == plain["check_g0"]  # the diagnostics are in the task's units too
    assert scaled["check_q0"] == pytest.approx(plain["check_q0"] / 10, abs=1e-4)  # the same critic's Q, / 10
    with pytest.raises(ValueError, match="reward_scale"):
        ddpg_balance.run_one(seed=0, steps=10, config={"reward_scale": 0.0})


def test_greedy_diagnostics_compare_the_critic_with_the_return_it_gets():
    from course_lib.agents.ddpg import DDPG
    from course_lib.returns import discounted_cumsum
    from course_lib.training import rollout

    env = ddpg_balance.make_env()
    agent = DDPG(27, env.action_space.low, env.action_space.high, seed=0)
    found = ddpg_balance.greedy_diagnostics(agent, env, seed=4)
    episode = rollout(agent, env, 4, record=("observations",))
    assert episode.terminated  # a fresh actor falls, so every step counts
    g = discounted_cumsum(episode.rewards, agent.config.gamma)
    q = agent.q_values(np.asarray(episode.observations, np.float32), agent.act(np.asarray(episode.observations)))
    assert found["check_g0"] == pytest.approx(g[0], abs=1e-4) and found["check_g"] == pytest.approx(g.mean(), abs=1e-4)
    assert found["check_q0"] == pytest.approx(q[0], abs=1e-4) and found["check_saturated"] == 0.0
    env.close()


def test_train_env_changes_the_training_starts_and_not_the_evaluations():
    config = {"critic_learning_starts": 10**4, "actor_learning_starts": 10**4, "buffer_size": 1000}
    plain = ddpg_balance.run_one(seed=1, steps=100, config=config, eval_every=100, eval_episodes=1)
    wide = ddpg_balance.run_one(seed=1, steps=100, config={**config, "train_env": {"init_noise": 0.2}},
                                eval_every=100, eval_episodes=1)
    assert wide["episode_lengths"] != plain["episode_lengths"]
    assert wide["eval_lengths"] == plain["eval_lengths"] and wide["check_length"] == plain["check_length"]


def test_the_critic_is_asked_what_the_standing_controller_is_worth():
    from course_lib.agents.ddpg import DDPG

    env_kwargs = {"torque_scale": 0.5, "horizon": 60}
    agent = DDPG(27, [-1.0] * 12, [1.0] * 12, seed=0)
    found = ddpg_balance.standing_pd_diagnostics(agent, env_kwargs, None, seed=2, reward_scale=2.0)
    env = ddpg_balance.make_env(env_kwargs)
    pd = ddpg_balance.StandingPD(torque_scale=0.5)
    episode = ddpg_balance.rollout(pd, env, 2, record=("observations",))
    assert episode.length == 60 and not episode.terminated  # it stands: the first half of its states count
    states = np.asarray(episode.observations[:30], np.float32)
    pd_actions = pd.act(states)
    assert np.allclose(pd_actions * 0.5, ddpg_balance.StandingPD().act(states), atol=1e-6)  # the same torques
    assert found["pd_q"] == pytest.approx(agent.q_values(states, pd_actions).mean() / 2, abs=1e-4)
    assert found["pd_q_actor"] == pytest.approx(agent.q_values(states, agent.act(states)).mean() / 2, abs=1e-4)
    g = ddpg_balance.discounted_cumsum(episode.rewards, agent.config.gamma)[:30]
    assert found["pd_g"] == pytest.approx(g.mean(), abs=1e-4)
    assert 0.29 < found["pd_g"] < 0.47  # 30 to 60 steps of about 0.01 each, discounted


def test_n_step_transitions_by_hand():
    from course_lib.episode import Episode

    rewards = np.array([1.0, 2.0, 3.0, 4.0])
    episode = Episode(rewards=rewards, terminated=True, truncated=False, reset_info={}, final_info={},
                      observations=np.arange(5, dtype=np.float32)[:, None], actions=np.zeros((4, 1)))
    found = ddpg_balance.n_step_transitions(episode, n=2, gamma=0.5)
    np.testing.assert_allclose(found["reward"], [1 + 0.5 * 2, 2 + 0.5 * 3, 3 + 0.5 * 4, 4])
    np.testing.assert_array_equal(found["next_obs"][:, 0], [2, 3, 4, 4])
    np.testing.assert_array_equal(found["elapsed"], [2, 2, 2, 1])
    np.testing.assert_array_equal(found["terminated"], [False, False, True, True])
    assert not found["truncated"].any()
    one = ddpg_balance.n_step_transitions(episode, n=1, gamma=0.5)
    np.testing.assert_allclose(one["reward"], rewards)
    with pytest.raises(ValueError, match="n must be"):
        ddpg_balance.n_step_transitions(episode, n=0, gamma=0.5)


def test_demonstrations_fill_the_memory_and_not_the_agents_steps():
    config = {"critic_learning_starts": 10**4, "actor_learning_starts": 10**4, "buffer_size": 5000,
              "demonstrations": {"steps": 300, "n": 10, "sigma": 0.02}, "env": {"torque_scale": 0.5},
              "normalize": 100}
    run = ddpg_balance.run_one(seed=1, steps=50, config=config, eval_every=50, eval_episodes=1)
    assert run["demo_steps"] == sum(run["demo_lengths"]) >= 300
    assert sum(run["episode_lengths"]) <= 50  # the agent's own steps are the run's


def test_lead_in_starts_episodes_where_the_standing_controller_has_led_the_robot():
    env = ddpg_balance.LeadIn(ddpg_balance.make_env({"torque_scale": 0.5}), 0.5, steps=40, sigma=0.0, seed=3)
    starts = []
    for seed in range(6):
        env.reset(seed=seed)
        starts.append(env.unwrapped.steps)
    assert all(0 <= k <= 40 for k in starts) and len(set(starts)) > 1  # k ~ U{0..40} steps already played
    plain = ddpg_balance.make_env({"torque_scale": 0.5})
    plain.reset(seed=0)
    assert plain.unwrapped.steps == 0
    with pytest.raises(ValueError, match="steps"):
        ddpg_balance.LeadIn(plain, 0.5, steps=-1, sigma=0.0, seed=0)


def test_a_runs_actor_replays_as_a_policy_on_standardised_observations():
    config = {"critic_learning_starts": 10**4, "actor_learning_starts": 10**4, "buffer_size": 1000,
              "normalize": 200, "env": {"torque_scale": 0.3}}
    run = ddpg_balance.run_one(seed=2, steps=100, config=config, eval_every=100, eval_episodes=1)
    policy = ddpg_balance.run_policy({**run, "config": config})
    assert policy.mean is not None
    task = ddpg_balance.make_env(config["env"])
    assert ddpg_balance.play(policy, ddpg_balance.CHECK_SEED, task) == (run["check_length"], run["check_return"])
    summary = ddpg_balance.kept_summary([run], [2], config)
    row = summary["runs"][0]
    assert row["stood"] == ddpg_balance.stood(policy, config["env"])
    assert len(row["stood"]) == ddpg_balance.STAND_EPISODES
    assert summary["balanced"] == 0 and not row["balances"] and "actor_state" not in row["run"]


@pytest.mark.parametrize("cell, config", [("kept", ddpg_balance.KEPT_CONFIG),
                                          ("kept_best", ddpg_balance.KEPT_BEST_CONFIG)])
def test_committed_kept_cell_matches_its_actors(results, cell, config):
    if cell not in results:
        pytest.skip(f"the {cell} cell has not finished every seed yet")
    kept = results[cell]
    assert kept["config"] == config and kept["seeds"] == list(ddpg_balance.KEPT_SEEDS)
    assert kept["balanced"] == sum(row["balances"] for row in kept["runs"])
    for row in kept["runs"]:
        assert row["run"]["eval_steps"][-1] == ddpg_balance.KEPT_STEPS
        policy, env = ddpg_balance.load_kept_policy(row["seed"], cell), kept["config"]["env"]
        assert ddpg_balance.play(policy, ddpg_balance.CHECK_SEED, ddpg_balance.make_env(env))[0] == \
            row["run"]["check_length"]
        assert ddpg_balance.stood(policy, env, episodes=2) == row["stood"][:2]


def test_select_episodes_end_the_run_with_the_best_evaluated_actor():
    config = {"critic_learning_starts": 100, "actor_learning_starts": 200, "buffer_size": 1000,
              "select_episodes": 2}
    run = ddpg_balance.run_one(seed=0, steps=300, config=config, eval_every=100, eval_episodes=1)
    assert len(run["select_returns"]) == 3 and run["best_step"] in (100, 200, 300)
    assert run["best_step"] == (1 + run["select_returns"].index(max(run["select_returns"]))) * 100
    policy = ddpg_balance.run_policy({**run, "config": config})
    assert ddpg_balance.play(policy, ddpg_balance.CHECK_SEED)[0] == run["check_length"]  # the best actor's
