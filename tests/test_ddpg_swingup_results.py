"""Lesson 08's swing-up grid: the committed file matches its maker and its cache; a tiny grid caches every
run, keeps the thesis cell's actor, reassembles from the cache alone and summarises."""

import json

import gymnasium as gym
import numpy as np
import pytest
import torch

from course_lib.agents.ddpg import Actor
from course_lib.checkpoints import read_weights
from course_lib.results import ddpg_swingup
from course_lib.results.best_actor import SELECT_SEED
from course_lib.results.ddpg_balance import ActorPolicy
from course_lib.training import evaluate

TINY = dict(critic_learning_starts=100, actor_learning_starts=200)
SHORT = dict(horizon=300)  # 3 s episodes keep the greedy evaluations short


def test_committed_results_match_their_maker_and_cache(tmp_path):
    if not ddpg_swingup.results_file().exists():
        pytest.skip(f"{ddpg_swingup.results_file()} not made yet")
    results = ddpg_swingup.load()
    assert results["steps"] == ddpg_swingup.STEPS and len(results["seeds"]) == ddpg_swingup.SEEDS
    assert results["cell_seeds"] == {name: ddpg_swingup.CELL_SEEDS[name] for name in results["cells"]
                                     if name in ddpg_swingup.CELL_SEEDS}
    assert set(results["cells"]) | set(results.get("missing", [])) == set(ddpg_swingup.CELLS)
    for name, cell in results["cells"].items():
        assert cell == json.loads(json.dumps(ddpg_swingup.CELLS[name])), f"cell {name} changed: re-make it"
        steps, returns = ddpg_swingup.curves(results, name)
        seeds = ddpg_swingup.seeds_of(results, name)
        assert steps[-1] == ddpg_swingup.CELL_STEPS.get(name, ddpg_swingup.STEPS)
        assert returns.shape == (len(seeds), len(steps))
        assert np.all(returns < 2000 * 0.01 * np.pi)  # at most dt pi per step for 2000 steps
    # the file's cells reassemble from the committed cache alone (the cache may already hold later cells)
    folder = ddpg_swingup.results_file().parent
    again = ddpg_swingup.run_grid(ddpg_swingup.CELLS, results["seeds"], ddpg_swingup.STEPS, folder / "runs",
                                  finished_only=True, cell_seeds=ddpg_swingup.CELL_SEEDS,
                                  cell_steps=ddpg_swingup.CELL_STEPS)
    assert {name: again["runs"][name] for name in results["cells"]} == results["runs"]
    for name in ddpg_swingup.KEEP_ACTORS:
        if name in results["cells"]:
            for seed in ddpg_swingup.seeds_of(results, name):
                assert ddpg_swingup.load_actor(seed, cell=name)(torch.zeros(1, 4)).shape == (1, 1)


@pytest.mark.slow
def test_a_tiny_grid_caches_keeps_the_actor_and_reassembles(tmp_path, monkeypatch):
    monkeypatch.setattr(ddpg_swingup, "Q_EVERY", 100)  # the critic's mean Q over every 100 updates
    cells = {name: dict(ddpg_swingup.CELLS[name], **TINY) for name in ("thesis", "positions window gru")}
    cells = {name: dict(cell, env={**cell.get("env", {}), **SHORT}) for name, cell in cells.items()}
    results = ddpg_swingup.run_grid({"thesis": cells["thesis"]}, [0, 1], 600, tmp_path / "runs", eval_every=300,
                                    eval_episodes=1, actor_dir=tmp_path, backend="local", progress=False)
    assert sorted(p.name for p in tmp_path.glob("*.pt")) == ["actor_seed0.pt", "actor_seed1.pt"]
    assert all("actor_state" not in run for run in results["runs"]["thesis"])
    assert ddpg_swingup.load_actor(1, tmp_path)(torch.zeros(2, 4)).shape == (2, 1)
    steps, returns = ddpg_swingup.curves(results, "thesis")
    np.testing.assert_array_equal(steps, [300, 600])
    run = results["runs"]["thesis"][0]  # the critic learns from step 100: 501 updates make 5 blocks of 100
    assert run["q_steps"] == [199, 299, 399, 499, 599] and len(run["q_mean"]) == 5
    # a grid still in progress: the finished cell comes back from the cache, the other is left out
    partial = ddpg_swingup.run_grid(cells, [0, 1], 600, tmp_path / "runs", eval_every=300, eval_episodes=1,
                                    finished_only=True)
    assert list(partial["cells"]) == ["thesis"] and partial["runs"]["thesis"] == results["runs"]["thesis"]
    (row,) = ddpg_swingup.summary(results, last=1)
    assert row["seeds"] == 2 and np.isfinite(row["final"]) and row["final_ci"] >= 0 and np.isfinite(row["q_max"])


def test_cells_with_their_own_seeds_measure_upright_and_keep_their_actors(tmp_path):
    cell_name = "ou in control steps"
    cell = dict(ddpg_swingup.CELLS[cell_name], **TINY, env=SHORT)
    assert cell["measure_upright"] and cell_name in ddpg_swingup.KEEP_ACTORS
    cells = {"thesis": dict(TINY, env=SHORT), cell_name: cell}
    results = ddpg_swingup.run_grid(cells, [0], 300, tmp_path / "runs", eval_every=300, eval_episodes=1,
                                    actor_dir=tmp_path, cell_seeds={cell_name: [3, 4]},
                                    backend="local", progress=False)
    assert list(results["cells"]) == ["thesis", cell_name] and results["cell_seeds"] == {cell_name: [3, 4]}
    assert ddpg_swingup.seeds_of(results, "thesis") == [0] and ddpg_swingup.seeds_of(results, cell_name) == [3, 4]
    assert sorted(p.name for p in tmp_path.glob("*.pt")) == ["actor_ou-in-control-steps_seed3.pt",
                                                              "actor_ou-in-control-steps_seed4.pt", "actor_seed0.pt"]
    for run in results["runs"][cell_name]:  # a 3 s episode has no last 10 s: its upright fraction counts 0.3 at most
        assert len(run["upright"]) == ddpg_swingup.UPRIGHT_EPISODES and all(0 <= f <= 0.3 for f in run["upright"])
    assert not ddpg_swingup.balances(results, cell_name).any()
    with pytest.raises(KeyError):
        ddpg_swingup.per_seed(results, "thesis", "upright")


def test_upright_fractions_count_the_last_window_and_the_missing_steps():
    class Env:  # upright from step 150 on; ends at step 300 (terminated on the second seed's episode)
        def reset(self, seed=None):
            self.t, self.end = 0, 300 if seed == 0 else 200
            return np.zeros(4, np.float32), {}

        def step(self, action):
            self.t += 1
            return np.zeros(4, np.float32), 0.0, self.t == self.end, False, {"upright": self.t > 150}

    class Zero:
        def act(self, obs):
            return np.zeros(1, np.float32)

    assert ddpg_swingup.upright_fractions(Zero(), Env(), 2, seed=0, window=200) == [0.75, 0.25]


def test_train_env_changes_the_training_environment_only(monkeypatch):
    made = []
    real = ddpg_swingup.make_env

    def recording(env=None, window=1):
        made.append(dict(env or {}))
        return real(env, window)

    monkeypatch.setattr(ddpg_swingup, "make_env", recording)
    cell = dict(ddpg_swingup.CELLS["random start angle"], **TINY, env=SHORT)
    run = ddpg_swingup.run_one(cell, seed=0, steps=300, eval_every=300, eval_episodes=1)
    assert made[0] == {**SHORT, "angle_spread": np.pi}  # the training environment: any start angle
    assert made[1:] and all(kwargs == SHORT for kwargs in made[1:])  # evaluations and upright fractions: hanging
    assert len(run["upright"]) == ddpg_swingup.UPRIGHT_EPISODES


def test_hidden_velocity_cells_see_a_window_of_positions():
    env = ddpg_swingup.make_env(ddpg_swingup.HIDDEN_VELOCITIES, ddpg_swingup.WINDOW)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2 * ddpg_swingup.WINDOW,)
    np.testing.assert_array_equal(obs[:2], obs[-2:])  # the first observation fills the window at a reset
    obs, *_ = env.step(np.array([1.0], np.float32))
    assert not np.array_equal(obs[-2:], obs[-4:-2]) and np.array_equal(obs[:2], obs[2:4])


def test_the_findings_are_the_comparison_rules_over_the_finished_cells():
    from course_lib import compare

    if not ddpg_swingup.results_file().exists():
        pytest.skip("swingup.json not made yet")
    results = ddpg_swingup.load()
    rows = ddpg_swingup.findings(results)
    assert len(rows) == len(ddpg_swingup.FINDINGS)
    done = [row for row in rows if row["verdict"] is not None]
    assert all(row["cell"] in results["runs"] and row["reference"] in results["runs"] for row in done)
    assert all(row["p_alone"] is None for row in rows if row["verdict"] is None)
    raw = [row["p_alone"] for row in done]
    np.testing.assert_allclose([row["verdict"].p for row in done], compare.holm(raw))
    sgd = next(row for row in done if row["cell"] == "sgd")
    want = compare.compare_groups(compare.Claim("lower"), ddpg_swingup.per_seed(results, "sgd", "final"),
                                  ddpg_swingup.per_seed(results, "thesis", "final"), p=sgd["verdict"].p)
    assert sgd["verdict"] == want


def test_value_bias_compares_the_critic_with_the_discounted_return(monkeypatch):
    env = ddpg_swingup.make_env(SHORT)
    agent = ddpg_swingup.DDPG(4, env.action_space.low, env.action_space.high, seed=0)
    monkeypatch.setattr(agent, "q_values", lambda obs, actions: np.full(len(obs), 1.0))  # a critic that says 1
    measured = ddpg_swingup.value_bias(agent, env, episodes=1, seed=0)
    # the same greedy episode by hand: its discounted return-to-go over the first half (the cut one's)
    obs, _ = env.reset(seed=0)
    rewards, done = [], False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(agent.act(obs))
        rewards.append(reward)
        done = terminated or truncated
    gamma = agent.config.gamma
    g = [sum(gamma ** k * r for k, r in enumerate(rewards[t:])) for t in range(len(rewards))]
    used = len(rewards) if terminated else len(rewards) // 2
    assert measured["q"] == 1.0 and measured["return"] == pytest.approx(np.mean(g[:used]), abs=1e-4)
    assert measured["bias"] == pytest.approx(1.0 - np.mean(g[:used]), abs=1e-4)


# value_bias of the hand-written episode loop it had before it went through rollout (issue 33), main 8f77356, before
# rounding: an untrained DDPG(seed=3) over 3 greedy episodes from seed 11, on a swing-up cut by its 3 s time limit,
# on the balance (whose episodes end in a terminal state) and on a window of positions
PINNED_BIAS = {
    "swing-up cut": (-0.00040041242027655244, 0.010906314958804595, -0.01130672737261363),
    "balance": (-0.0006582190399058163, 0.8397311324947054, -0.8403893514780746),
    "positions window": (0.0009671053267084062, 0.00988198469585766, -0.008914879375940148),
}


def test_value_bias_is_that_of_the_hand_written_loop_it_replaced(monkeypatch):
    import gymnasium as gym

    monkeypatch.setattr(ddpg_swingup, "round", lambda value, digits=None: value, raising=False)  # unrounded
    envs = {"swing-up cut": ddpg_swingup.make_env(SHORT), "balance": gym.make("course/CartPoleBalance-v0"),
            "positions window": ddpg_swingup.make_env(dict(horizon=200, **ddpg_swingup.HIDDEN_VELOCITIES),
                                                      ddpg_swingup.WINDOW)}
    for name, env in envs.items():
        agent = ddpg_swingup.DDPG(env.observation_space.shape[0], env.action_space.low, env.action_space.high,
                                  seed=3)
        measured = ddpg_swingup.value_bias(agent, env, 3, 11)
        np.testing.assert_allclose([measured["q"], measured["return"], measured["bias"]], PINNED_BIAS[name],
                                   rtol=1e-12, atol=0, err_msg=name)


@pytest.mark.parametrize("name", ["random start, best actor", "random start, best of 10"])
def test_keep_best_ends_with_the_actor_of_the_best_evaluation(name):
    cell = dict(ddpg_swingup.CELLS[name], **TINY, env=SHORT, upright_at=[300, 900])
    run = ddpg_swingup.run_one(cell, seed=0, steps=900, eval_every=300, eval_episodes=1, keep_actor=True)
    assert run["eval_steps"] == [300, 600, 900] and set(run["upright_at"]) == {"300", "900"}
    picked_on = run.get("select_returns", run["eval_returns"])  # the selection's own episodes, if it has them
    best = int(np.argmax(picked_on))  # the first of equal returns
    assert run["best_step"] == run["eval_steps"][best] and run["best_return"] == picked_on[best]
    assert run["upright"] == run["upright_at"]["900"]["best"]  # the run ends with the best actor
    # the kept actor replays the evaluation that picked it (seeded with its index, or from SELECT_SEED)
    actor = Actor(4, [-1.0], [1.0])
    actor.load_state_dict(read_weights(run["actor_state"]))
    n = cell.get("select_episodes", 1)
    env = gym.vector.SyncVectorEnv([lambda: ddpg_swingup.make_env(SHORT)] * n)
    seed = best if n == 1 else SELECT_SEED + n * best
    assert round(float(np.mean(evaluate(ActorPolicy(actor), env, n, seed=seed))), 4) == run["best_return"]
