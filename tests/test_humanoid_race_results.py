"""Lesson 10's result maker (``python -m course_lib.results make humanoid_race``) at a tiny size, the race measures,
the steering reference in the registered env's conventions, and the shipped best PPO policy when it is there."""

import json

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

from course_lib.envs.humanoid.baseline import GoStraightPolicy, SteeringPolicy
from course_lib.envs.humanoid.race_stats import run_races, summarize
from course_lib.results import grid, humanoid_race

TINY = {"track_length": 0.6, "horizon": 60, "eval_races": 1, "final_seeds": [0, 1]}


def _tiny_ppo(seed=0):
    return humanoid_race.run_one("ppo", seed, 256, {"n_steps": 128}, eval_every=128, **TINY)


def test_a_tiny_ppo_run_records_curves_evaluations_final_races_and_its_policy():
    run = _tiny_ppo()
    assert len(run["episode_returns"]) == len(run["episode_lengths"]) == len(run["episode_ends"]) >= 2
    assert set(run["episode_ends"]) <= {"finished", "left", "fell", "time"}
    assert [e["step"] for e in run["evaluations"]] == [128, 256]
    assert run["final"]["summary"]["races"] == 2 and len(run["final"]["races"]) == 2
    assert all(len(r["path"]) >= 2 for r in run["final"]["races"])
    policy = humanoid_race.policy_from_state(run["policy_state"])
    again = humanoid_race.check_race(policy, TINY["track_length"], TINY["horizon"])
    assert again == run["check"]
    assert json.loads(json.dumps(run)) == run  # what the grid caches


def test_the_same_seed_gives_the_same_run():
    first, second = _tiny_ppo(), _tiny_ppo()
    assert first["episode_returns"] == second["episode_returns"] and first["check"] == second["check"]


def test_a_tiny_ddpg_run_uses_ou_noise_at_the_race_step():
    config = {**humanoid_race.ALGORITHMS["ddpg"], "critic_learning_starts": 40, "actor_learning_starts": 80}
    run = humanoid_race.run_one("ddpg", 0, 160, config, eval_every=80, **TINY)
    assert humanoid_race.ALGORITHMS["ddpg"]["noise_dt"] == 0.016
    assert "policy_state" not in run and len(run["evaluations"]) == 2
    with pytest.raises(ValueError, match="algorithm must be one of"):
        humanoid_race.run_one("trpo", 0, 10, {}, **TINY)


def test_the_grid_has_one_run_per_algorithm_and_seed_with_distinct_cache_files():
    runs = humanoid_race.runs()
    assert len(runs) == len(humanoid_race.ALGORITHMS) * humanoid_race.SEEDS
    assert len({grid.cache_name(k) for k in runs}) == len(runs)
    assert humanoid_race.EVAL_EVERY % 2048 == 0  # a block ends on an empty PPO rollout


def test_assemble_keeps_the_best_ppo_policy_and_lists_what_is_missing(tmp_path):
    finished = {"ppo seed=0": _tiny_ppo(0), "ppo seed=1": _tiny_ppo(1)}
    finished["ppo seed=1"]["final"]["summary"]["finish_rate"] = 1.0  # the better one, whatever it scored
    baseline = {"go straight": {"summary": {}, "races": []}}
    results = humanoid_race.assemble(finished, tmp_path, baseline)
    assert results["best_ppo"]["key"] == "ppo seed=1"
    assert "policy_state" not in results["runs"]["ppo seed=1"]
    assert set(results["missing"]) == {k for k in humanoid_race.runs() if k not in finished}
    policy = humanoid_race.load_best_policy(tmp_path)
    assert humanoid_race.check_race(policy, TINY["track_length"], TINY["horizon"]) == finished["ppo seed=1"]["check"]


def test_summary_pools_steps_for_y_and_averages_races_for_speed():
    records = [dict(finished=True, left_track=False, fell=False, steps=3, sum_y=3.0, sum_abs_y=3.0, speed=0.5,
                    **{"return": 10.0}),
               dict(finished=False, left_track=True, fell=False, steps=1, sum_y=-1.0, sum_abs_y=1.0, speed=0.1,
                    **{"return": -5.0})]
    s = summarize(records)
    assert s["finish_rate"] == 0.5 and s["leave_rate"] == 0.5 and s["fall_rate"] == 0.0
    assert s["mean_y"] == pytest.approx(0.5) and s["mean_abs_y"] == pytest.approx(1.0)
    assert s["side_bias"] == pytest.approx(0.5) and s["mean_forward_speed"] == pytest.approx(0.3)
    with pytest.raises(ValueError):
        summarize([])


def test_go_straight_finishes_a_short_track_and_races_are_seeded():
    env = humanoid_race.make_env(track_length=0.5, horizon=200)
    races = run_races(GoStraightPolicy.for_env(env), [3, 3], env, path_every=10)
    env.close()
    assert races[0] == races[1] and races[0]["finished"] and races[0]["x"] >= 0.5


def test_the_steering_policy_reads_scaled_observations_and_answers_normalized_actions():
    plain = gym.make("course/HumanoidRace-v0", normalized_actions=False)
    scaled = humanoid_race.make_env()
    obs_plain, _ = plain.reset(seed=1)
    obs_scaled, _ = scaled.reset(seed=1)
    reference = SteeringPolicy(plain.unwrapped.command_low, plain.unwrapped.command_high)
    for _ in range(30):
        action = SteeringPolicy.for_env(scaled).act(obs_scaled)
        np.testing.assert_allclose(scaled.unwrapped.command_for(action), reference.act(obs_plain), atol=1e-5)
        obs_plain, *_ = plain.step(reference.act(obs_plain))
        obs_scaled, *_ = scaled.step(action)
    plain.close()
    scaled.close()


def test_the_shipped_best_policy_still_scores_what_its_file_records():
    path = humanoid_race.results_file()
    if not path.with_name("policy_ppo_best.pt").exists():
        pytest.skip("no shipped policy yet: python -m course_lib.results make humanoid_race")
    check = humanoid_race.load()["best_ppo"]["check"]
    again = humanoid_race.check_race(humanoid_race.load_best_policy())
    assert again["steps"] == check["steps"]
    assert again["return"] == pytest.approx(check["return"], rel=1e-4)
    assert again["x"] == pytest.approx(check["x"], abs=1e-3)


def _run(finish_rate, mean_return, side_bias=0.0, lengths=(100, 900), ends=(1000, 499_000)):
    summary = dict(finish_rate=finish_rate, mean_return=mean_return, mean_forward_speed=0.6, mean_abs_y=0.5,
                   mean_y=0.5 * side_bias, side_bias=side_bias)
    return {"final": {"summary": summary}, "episode_lengths": list(lengths), "episode_end_steps": list(ends)}


def test_comparison_reads_each_finding_from_the_runs():
    baseline = {"go straight": {"summary": {"finish_rate": 0.5}}}
    ppo = [_run(1.0, 1000.0, -1.0), _run(0.0, 600.0), _run(1.0, 1010.0, 0.2, lengths=(900, 100))]
    rows = {row[0]: row[2:] for row in humanoid_race.comparison({"ppo": ppo}, baseline)}
    assert rows["PPO better than DDPG (final greedy return)"] == ("not run yet", "-")
    assert rows["PPO episodes shorter in the first 200k steps"] == (
        "100 vs 900; 100 vs 900; 900 vs 100 steps (early vs end)", "2 of 3 seeds")
    assert rows["PPO beats go-straight (finish rate)"] == ("1.00, 0.00, 1.00 vs 0.50", "2 of 3 seeds")
    assert rows["mean forward speed (best PPO)"] == ("0.60 m/s", "yes")
    assert rows["biased to one side (side bias, best PPO)"] == ("+0.20 (seeds: -1.00, +0.00, +0.20)", "no")

    returns = [r["final"]["summary"]["mean_return"] for r in ppo]
    for ddpg_returns, agree in (((100.0, 120.0, 110.0), "yes"), ((500.0, 700.0, 600.0), "direction only")):
        p = stats.ttest_ind(returns, ddpg_returns, equal_var=False).pvalue
        ddpg = [_run(0.0, r) for r in ddpg_returns]
        finding = humanoid_race.comparison({"ppo": ppo, "ddpg": ddpg}, baseline)[0]
        assert finding[2].startswith("870 +- 581 vs ") and finding[2].endswith(f"p = {p:.3f}")
        assert finding[3].startswith(agree) and (p < 0.05) == (agree == "yes")
    for ddpg_returns, agree in (((2000.0, 2100.0), "no, DDPG better"), ((900.0, 1000.0), "no, no clear difference")):
        reversed_order = humanoid_race.comparison({"ppo": ppo, "ddpg": [_run(0.0, r) for r in ddpg_returns]}, baseline)
        assert reversed_order[0][3].startswith(agree)
