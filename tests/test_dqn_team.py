"""The keepaway DQN team: each keeper's rewards are the framework's keeperReward, counted by hand from the
simulator's cycle loop on a seeded episode; the champion's network, its warm-up, one transition per
decision."""

import numpy as np
import pytest
import torch

from course_lib.agents.dqn_team import CHAMPION, DQNTeam, train_episodes
from course_lib.envs.keepaway import KeepawayEnv

SMALL = dict(CHAMPION, hidden=(4,))


def recorded_episode(env, team, seed):
    """Train ``team`` on one episode of ``env`` (epsilon 1, no learning); return the decisions as (keeper,
    cycle), the end cycle and, per keeper, the cycles in which it gave K1's command (decisions and
    follow-through kicks), read from the simulator's cycle loop."""
    commands, infos = {k: [] for k in range(env.n_keepers)}, []
    play_cycle, reset, step = env._play_cycle, env.reset, env.step

    def recording_cycle(holder, command):
        if holder >= 0:
            commands[holder].append(env._cycles)
        return play_cycle(holder, command)

    def recording(call):
        def wrapped(*args, **kwargs):
            out = call(*args, **kwargs)
            infos.append(out[-1])
            return out
        return wrapped

    env._play_cycle, env.reset, env.step = recording_cycle, recording(reset), recording(step)
    train_episodes(env, team, 0, 1, seed, learn_after=10)
    return [(i["keeper"], i["cycle"]) for i in infos[:-1]], infos[-1]["cycle"], commands


def framework_rewards(decisions, end, commands, keeper):
    """``keeper``'s rewards by hand: from each of its decisions to its next one (or to the end), the cycles
    since its last command before then, and the same counted from the decision itself."""
    mine = [c for k, c in decisions if k == keeper]
    ends = mine[1:] + [end]
    since_action = [stop - max(c for c in commands[keeper] if c < stop) for stop in ends]
    return since_action, [stop - start for start, stop in zip(mine, ends)]


@pytest.mark.parametrize("smdp", ["keeper", "team"])
def test_each_keepers_rewards_are_the_cycles_since_its_last_kick(smdp):
    team = DQNTeam(13, 3, 3, team="heterogeneous", dqn=SMALL)
    decisions, end, commands = recorded_episode(KeepawayEnv(smdp=smdp, world_models=False), team, seed=4)
    follow_through = 0
    for k in range(3):
        since_action, since_decision = framework_rewards(decisions, end, commands, k)
        buffer = team.agent(k).buffer
        np.testing.assert_array_equal(buffer.rewards[: len(buffer)], since_action)
        assert list(buffer.terminated[: len(buffer)]) == [False] * (len(since_action) - 1) + [True] * bool(
            since_action)
        follow_through += sum(a < d for a, d in zip(since_action, since_decision))
    assert follow_through > 0  # some pass took more than one kick: the two counts differ on this episode


def test_the_champion_learns_after_its_warm_up_episodes():
    team = DQNTeam(13, 3, 3, seed=0)
    times = train_episodes(KeepawayEnv(scale_obs=False), team, 0, 3, seed=0, learn_after=2)
    agent = team.agent(0)
    assert len(times) == 3 and min(times) > 0
    assert agent.updates > 0 and len(agent.buffer) == agent.env_steps
    assert [layer.out_features for layer in agent.q_net.modules() if isinstance(layer, torch.nn.Linear)] == [
        200, 30, 3]


def test_every_decision_stores_one_transition(monkeypatch):
    decisions = []
    decide = DQNTeam.decide
    monkeypatch.setattr(DQNTeam, "decide", lambda self, *a: decisions.append(1) or decide(self, *a))
    team = DQNTeam(13, 3, 3, dqn=SMALL)
    train_episodes(KeepawayEnv(scale_obs=False), team, 0, 2, seed=1, learn_after=10)
    assert team.agent(0).env_steps == len(team.agent(0).buffer) == len(decisions) > 0


def test_an_open_transition_needs_its_cycles():
    team = DQNTeam(2, 3, 3, dqn=SMALL)
    team.decide(0, np.zeros(2, np.float32), None, epsilon=1.0, learn=False)
    with pytest.raises(ValueError, match="cycles since its last action"):
        team.decide(0, np.zeros(2, np.float32), None, epsilon=1.0, learn=False)
