"""The committed PPO walk-speed result matches its maker, and each shipped policy still scores what the file
records on its short check episode."""

import numpy as np
import pytest

from course_lib.results import ppo_walkspeed


@pytest.fixture(scope="module")
def results():
    if not ppo_walkspeed.results_file().exists():
        pytest.skip("ppo_walkspeed not made yet")
    return ppo_walkspeed.load()


def test_committed_walkspeed_result_matches_its_maker(results):
    assert results["steps"] == ppo_walkspeed.STEPS and results["seeds"] == list(range(ppo_walkspeed.SEEDS))
    assert list(results["runs"]) == list(ppo_walkspeed.runs())
    for run in results["runs"].values():
        ends = np.array(run["episode_end_steps"])
        assert np.all(np.diff(ends) > 0) and ends[-1] <= ppo_walkspeed.STEPS
        assert run["eval_steps"][-1] == ppo_walkspeed.STEPS
        assert len(run["trace"]["v_x"]) == len(run["trace"]["u_x"]) > 0
    assert ppo_walkspeed.results_file().with_name("README.md").read_text().startswith("# Results:")


@pytest.mark.parametrize("seed", range(ppo_walkspeed.SEEDS))
def test_shipped_policy_still_scores_what_its_file_records(results, seed):
    policy = ppo_walkspeed.load_policy(seed)
    check = ppo_walkspeed.speed_trace(policy, seed=20_000 + seed, steps=ppo_walkspeed.CHECK_STEPS)
    # the reward counts steps within epsilon of v_ref; allow a step or two where float rounding differs
    assert check["reward"] == pytest.approx(results["runs"][f"seed={seed}"]["check_reward"], abs=2)
