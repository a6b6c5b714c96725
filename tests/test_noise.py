"""Exploration noise: the OU process's stationary variance sigma^2 / (2 theta), its correlation time, the Euler
step agreeing for small theta dt, resets of single rows, Gaussian noise, determinism and clear errors."""

import numpy as np
import pytest

from course_lib.noise import GaussianNoise, OrnsteinUhlenbeckNoise


@pytest.mark.parametrize("method", ["exact", "euler"])
def test_ou_stationary_variance_and_correlation(method):
    noise = OrnsteinUhlenbeckNoise(1, n_envs=200, theta=0.15, sigma=0.2, dt=1.0 if method == "exact" else 0.1,
                                   method=method, seed=0)
    for _ in range(200 if method == "exact" else 600):  # many correlation times: the start is forgotten
        noise.sample()
    samples = np.stack([noise.sample() for _ in range(400)])[..., 0]  # (time, envs)
    assert samples.var() == pytest.approx(0.2**2 / (2 * 0.15), rel=0.1)
    assert noise.stationary_std == pytest.approx(0.2 / np.sqrt(0.3))
    if method == "exact":  # one step apart the correlation is exp(-theta dt)
        lag1 = np.mean([np.corrcoef(samples[:-1, i], samples[1:, i])[0, 1] for i in range(200)])
        assert lag1 == pytest.approx(np.exp(-0.15), abs=0.03)


def test_ou_reset_of_some_rows_and_determinism():
    a = OrnsteinUhlenbeckNoise(2, n_envs=3, mu=0.5, seed=1)
    b = OrnsteinUhlenbeckNoise(2, n_envs=3, mu=0.5, seed=1)
    for _ in range(5):
        np.testing.assert_array_equal(a.sample(), b.sample())
    a.reset(np.array([False, True, False]))
    np.testing.assert_array_equal(a.x[1], [0.5, 0.5])
    assert not np.allclose(a.x[0], 0.5)
    a.reset()
    np.testing.assert_array_equal(a.x, 0.5)


def test_gaussian_noise_and_errors():
    noise = GaussianNoise(3, n_envs=1000, sigma=0.3, seed=0)
    assert noise.sample().shape == (1000, 3) and noise.sample().std() == pytest.approx(0.3, rel=0.05)
    with pytest.raises(ValueError, match="theta"):
        OrnsteinUhlenbeckNoise(1, theta=0.0)
    with pytest.raises(ValueError, match="method"):
        OrnsteinUhlenbeckNoise(1, method="milstein")
    with pytest.raises(ValueError, match="sigma"):
        GaussianNoise(1, sigma=-1.0)
