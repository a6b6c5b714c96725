"""The no-learning controller measurements of the torque balance: the scripted disturbances do what they say, and
the committed file matches its maker and cache."""

import numpy as np
import pytest

from course_lib.results import ddpg_balance_controllers as controllers


class Ones:
    def act(self, obs, explore=False):
        return np.full(12, 0.5)


def test_scripted_disturbances():
    obs = np.zeros(27)
    off = controllers.Scripted(Ones(), off=2)
    off.reset(0)
    assert [off.act(obs)[0] for _ in range(3)] == [0.0, 0.0, 0.5]
    kicked = controllers.Scripted(Ones(), kick=0.1)
    kicked.reset(3)
    first, second = kicked.act(obs), kicked.act(obs)
    assert not np.allclose(first, 0.5) and np.allclose(second, 0.5)
    masked = controllers.Scripted(Ones(), noise=0.1, mask=controllers.PITCH)
    masked.reset(4)
    a = masked.act(obs)
    assert np.allclose(a[~controllers.PITCH], 0.5) and not np.allclose(a[controllers.PITCH], 0.5)
    big = controllers.Scripted(Ones(), kick=100.0)
    big.reset(5)
    assert np.all(np.abs(big.act(obs)) <= 1)  # clipped to the action's bounds


def test_a_controller_plays_its_episodes():
    run = controllers.play_controller("zero torque", 2)
    assert run["horizon_s"] == 10.0 and all(0.1 < s < 0.3 for s in run["stood_s"])
    assert controllers.held_for(0.02) == {"dt": 0.02, "substeps": 8, "horizon": 500}


def test_committed_file_matches_its_maker_and_cache():
    path = controllers.EXPERIMENT.file("controllers.json")
    if not path.exists():
        pytest.skip("ddpg_balance_controllers not made yet")
    committed = controllers.load()
    (cells,) = controllers.EXPERIMENT.finished()
    assert list(committed["controllers"]) == list(controllers.CONTROLLERS) == list(cells)
    assert committed["controllers"]["StandingPD"]["stood_s"] == [10.0] * controllers.EPISODES
