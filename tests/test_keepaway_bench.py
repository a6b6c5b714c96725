"""The keepaway benchmark: its fixed-policy table and the champion DQN's short training path."""

import numpy as np
import torch

from course_lib.bench import keepaway as bench
from course_lib.envs.keepaway import KeepawayEnv


def test_fixed_policy_rows_name_both_hand_coded_thresholds(capsys):
    assert bench.main(["--episodes", "2", "--policies", "hand_coded", "hand_coded_5m", "--speed-episodes", "2"]) == 0
    out = capsys.readouterr().out
    assert "Hand-coded 10 m" in out and "Hand-coded 5 m" in out and "95% CI" in out
    assert "true-world mode" in out and "world-model mode" in out and "simulated cycles per CPU second" in out


def test_champion_learns_after_its_warm_up_episodes(monkeypatch):
    monkeypatch.setattr(bench, "LEARN_AFTER_EPISODES", 2)
    agent, times = bench.train_champion(KeepawayEnv(), episodes=3, seed=0)
    assert times.shape == (3,) and np.all(times > 0)
    assert agent.updates > 0 and len(agent.buffer) == agent.env_steps
    assert [layer.out_features for layer in agent.q_net.modules() if isinstance(layer, torch.nn.Linear)] == [
        200, 30, 3]


def test_champion_stores_one_transition_per_decision_in_either_smdp(monkeypatch):
    from course_lib.agents.dqn import DQN

    decisions = []
    choose = DQN.epsilon_greedy
    monkeypatch.setattr(DQN, "epsilon_greedy", lambda self, obs, eps: decisions.append(1) or choose(self, obs, eps))
    for smdp in ("keeper", "team"):
        decisions.clear()
        agent, _ = bench.train_champion(KeepawayEnv(smdp=smdp, scale_obs=False), episodes=2, seed=1)
        assert agent.env_steps == len(agent.buffer) == len(decisions) > 0  # every decision's transition, once


def test_learned_calibration_prints_the_comparison(capsys, monkeypatch):
    monkeypatch.setattr(bench, "LEARN_AFTER_EPISODES", 1)
    assert bench.main(["--learned", "2", "--episodes", "2"]) == 0
    out = capsys.readouterr().out
    assert "greedy evaluation over 2 episodes" in out and "thesis' champion: 18.4" in out
