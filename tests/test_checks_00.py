import numpy as np

from course_lib.grading.runner import run_check

MUTANTS = {
    "00.discounted_return": [
        lambda rewards, gamma: float(np.sum(rewards)),  # forgot to discount
        lambda rewards, gamma: float(np.sum(rewards * gamma ** np.arange(1, len(rewards) + 1))),  # one power too many
        lambda rewards, gamma: float(np.sum(rewards[::-1] * gamma ** np.arange(len(rewards)))),  # discounts backwards
    ],
}


def test_hint_names_the_mistake():
    assert "plain sum" in run_check("00.discounted_return", MUTANTS["00.discounted_return"][0]).message
    assert "once too often" in run_check("00.discounted_return", MUTANTS["00.discounted_return"][1]).message
    assert "discounted from the end" in run_check("00.discounted_return", MUTANTS["00.discounted_return"][2]).message
