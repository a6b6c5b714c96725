"""Off-policy linear prediction on Baird's counterexample: semi-gradient TD and DP diverge, TDC converges.

After Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), sections 11.2 to 11.7.
The values are linear, v(s, w) = w . x(s), and transitions come from a behaviour policy b, not the target pi.
With rho = pi(A given S) / b(A given S) and delta = R + gamma w . x(S') - w . x(S), the updates are

    semi-gradient TD (eq. 11.2):   w <- w + alpha rho delta x(S)
    TDC (section 11.7):            w <- w + alpha rho (delta x(S) - gamma x(S') (x(S) . v))
                                   v <- v + beta rho (delta - v . x(S)) x(S)

Semi-gradient DP (eq. 11.9) applies the expected TD update to every state at once; it diverges too.
Figure 11.5 judges the weights by the value error and the projected Bellman error (sections 11.4 and 11.7):

    VE(w) = || v_w - v_pi ||_mu^2            PBE(w) = || Pi (r_pi + gamma P_pi v_w - v_w) ||_mu^2
"""

from __future__ import annotations

import numpy as np

from course_lib.envs.baird import BairdCounterexample


def importance_ratio(target_probs: np.ndarray, behaviour_probs: np.ndarray, action: int) -> float:
    """The per-step importance-sampling ratio rho = pi(a given s) / b(a given s).

    Args:
        target_probs, behaviour_probs: arrays (n_actions,), pi(. given s) and b(. given s) in this state.
        action: the action the behaviour policy took (b(action given s) must be > 0).
    """
    behaviour = float(behaviour_probs[action])
    if behaviour <= 0.0:
        raise ValueError(f"the behaviour policy took action {action}, which it gives probability {behaviour}")
    return float(target_probs[action]) / behaviour


def td_update(
    w: np.ndarray, x: np.ndarray, x_next: np.ndarray, reward: float, rho: float, alpha: float, gamma: float
) -> np.ndarray:
    """Off-policy semi-gradient TD(0) for linear values v(s, w) = w . x(s) (Sutton & Barto, eq. 11.2):

        delta = R + gamma w . x(S') - w . x(S)          w <- w + alpha rho delta x(S)

    Args:
        w: weights (d,). Not modified.
        x, x_next: feature vectors of S_t and S_{t+1}, (d,).
        reward: R_{t+1}.
        rho: importance-sampling ratio of A_t.
        alpha: step size.
        gamma: discount.

    Returns:
        The new weights (d,).
    """
    delta = reward + gamma * (w @ x_next) - w @ x
    return w + alpha * rho * delta * x


def expected_dp_update(
    w: np.ndarray,
    features: np.ndarray,
    transition_matrix: np.ndarray,
    expected_rewards: np.ndarray,
    gamma: float,
    alpha: float,
) -> np.ndarray:
    """One sweep of semi-gradient DP (Sutton & Barto, eq. 11.9), every state updated with equal weight:

        w <- w + (alpha / |S|) sum_s ( E_pi[R + gamma v(S', w) given s] - v(s, w) ) x(s)
           = w + (alpha / |S|) X^T ( r_pi + gamma P_pi X w - X w )

    Args:
        w: weights (d,). Not modified.
        features: X, (|S|, d), row s = x(s).
        transition_matrix: P_pi, (|S|, |S|), the target policy's state transitions.
        expected_rewards: r_pi, (|S|,).
        gamma: discount.
        alpha: step size.

    Returns:
        The new weights (d,).
    """
    values = features @ w
    expected_error = expected_rewards + gamma * transition_matrix @ values - values
    return w + alpha / features.shape[0] * features.T @ expected_error


def tdc_update(
    w: np.ndarray,
    v: np.ndarray,
    x: np.ndarray,
    x_next: np.ndarray,
    reward: float,
    rho: float,
    alpha: float,
    beta: float,
    gamma: float,
) -> tuple[np.ndarray, np.ndarray]:
    """TD with gradient correction (TDC, Sutton & Barto section 11.7):

        delta = R + gamma w . x' - w . x
        w <- w + alpha rho (delta x - gamma x' (x . v))
        v <- v + beta rho (delta - v . x) x

    v is the secondary weight vector that estimates E[x x^T]^{-1} E[rho delta x].

    Args:
        w, v: primary and secondary weights (d,). Not modified.
        x, x_next: feature vectors of S_t and S_{t+1}.
        reward, rho: R_{t+1} and the importance ratio of A_t.
        alpha, beta: step sizes of w and v.
        gamma: discount.

    Returns:
        (new w, new v).
    """
    delta = reward + gamma * (w @ x_next) - w @ x
    new_w = w + alpha * rho * (delta * x - gamma * x_next * (x @ v))
    new_v = v + beta * rho * (delta - v @ x) * x
    return new_w, new_v


def _check_weights(
    problem: BairdCounterexample, w0: np.ndarray, alpha: float, length: int, what: str
) -> np.ndarray:
    w0 = np.asarray(w0, dtype=float)
    if w0.shape != (problem.features.shape[1],):
        raise ValueError(f"w0 must have shape ({problem.features.shape[1]},), got {w0.shape}")
    if alpha <= 0 or length < 0:
        raise ValueError(f"need alpha > 0 and {what} >= 0, got alpha={alpha}, {what}={length}")
    return w0


def _off_policy_transitions(problem: BairdCounterexample, steps: int, seed: int):
    """Yield (rho, x, x_next, reward) along one trajectory of the behaviour policy, S_0 uniform."""
    rng = np.random.default_rng(seed)
    state = int(rng.integers(problem.n_states))
    for _ in range(steps):
        action = problem.sample_action(problem.behaviour_policy, state, rng)
        next_state = problem.sample_next_state(state, action, rng)
        rho = importance_ratio(problem.target_policy[state], problem.behaviour_policy[state], action)
        yield rho, problem.features[state], problem.features[next_state], problem.rewards[state, action]
        state = next_state


def semi_gradient_td(
    problem: BairdCounterexample, w0: np.ndarray, alpha: float = 0.01, steps: int = 1000, seed: int = 0
) -> np.ndarray:
    """Off-policy semi-gradient TD(0) (:func:`td_update`) on a behaviour-policy trajectory (Fig. 11.2 left).

    Args:
        problem: the process, its features, gamma and policies.
        w0: initial weights (8,); the book uses (1, 1, 1, 1, 1, 1, 10, 1).
        alpha: step size. Default 0.01.
        steps: number of transitions.
        seed: seeds the start state and the trajectory.

    Returns:
        float array (steps + 1, 8): row t holds w_t (row 0 is w0).
    """
    w = _check_weights(problem, w0, alpha, steps, "steps")
    history = [w]
    for rho, x, x_next, reward in _off_policy_transitions(problem, steps, seed):
        w = td_update(w, x, x_next, reward, rho, alpha, problem.gamma)
        history.append(w)
    return np.array(history)


def dp_sweep_matrix(problem: BairdCounterexample, alpha: float) -> np.ndarray:
    """The matrix A of one semi-gradient DP sweep, w_{k+1} = A w_k (rewards are zero in Baird's problem):

        A = I + (alpha / |S|) X^T (gamma P_pi X - X)

    The weights grow without bound exactly when the spectral radius of A exceeds 1.
    A has the eigenvalue 1 on the null space of X (weight changes that change no value).
    So a radius of exactly 1 means "bounded".

    Returns:
        float array (8, 8).
    """
    features = problem.features
    p_pi = problem.policy_transition_matrix(problem.target_policy)
    drift = features.T @ (problem.gamma * p_pi @ features - features) / features.shape[0]
    return np.eye(features.shape[1]) + alpha * drift


def semi_gradient_dp(
    problem: BairdCounterexample, w0: np.ndarray, alpha: float = 0.01, sweeps: int = 1000
) -> np.ndarray:
    """Synchronous semi-gradient DP (:func:`expected_dp_update`) for the target policy (Figure 11.2, right).

    Returns:
        float array (sweeps + 1, 8): row k holds w after k sweeps (row 0 is w0).
    """
    w = _check_weights(problem, w0, alpha, sweeps, "sweeps")
    transition_matrix = problem.policy_transition_matrix(problem.target_policy)
    expected_rewards = problem.policy_rewards(problem.target_policy)
    history = [w]
    for _ in range(sweeps):
        w = expected_dp_update(w, problem.features, transition_matrix, expected_rewards, problem.gamma, alpha)
        history.append(w)
    return np.array(history)


def tdc(
    problem: BairdCounterexample,
    w0: np.ndarray,
    alpha: float = 0.005,
    beta: float = 0.05,
    steps: int = 1000,
    seed: int = 0,
) -> np.ndarray:
    """TDC (:func:`tdc_update`) along one behaviour-policy trajectory, v starting at 0 (Figure 11.5, left).

    Args:
        problem, w0, steps, seed: as in :func:`semi_gradient_td`.
        alpha, beta: step sizes of w and of the secondary vector v. Defaults 0.005 and 0.05 (Figure 11.5).

    Returns:
        float array (steps + 1, 8): row t holds w_t.
    """
    w = _check_weights(problem, w0, alpha, steps, "steps")
    v = np.zeros_like(w)
    history = [w]
    for rho, x, x_next, reward in _off_policy_transitions(problem, steps, seed):
        w, v = tdc_update(w, v, x, x_next, reward, rho, alpha, beta, problem.gamma)
        history.append(w)
    return np.array(history)


def expected_tdc(
    problem: BairdCounterexample, w0: np.ndarray, alpha: float = 0.005, beta: float = 0.05, sweeps: int = 1000
) -> np.ndarray:
    """The expected (synchronous) version of TDC (Figure 11.5, right).

    Each sweep applies the expectation of :func:`tdc_update` under the behaviour policy's state distribution
    mu, with D = diag(mu) and E_b[rho given s] = 1:

        delta_w = r_pi + gamma P_pi X w - X w
        w <- w + alpha ( X^T D delta_w - gamma (P_pi X)^T D X v )
        v <- v + beta ( X^T D delta_w - X^T D X v )

    Returns:
        float array (sweeps + 1, 8).
    """
    w = _check_weights(problem, w0, alpha, sweeps, "sweeps")
    features, weighting = problem.features, np.diag(problem.state_distribution())
    transition_matrix = problem.policy_transition_matrix(problem.target_policy)
    expected_rewards = problem.policy_rewards(problem.target_policy)
    v = np.zeros_like(w)
    history = [w]
    for _ in range(sweeps):
        values = features @ w
        bellman_error = expected_rewards + problem.gamma * transition_matrix @ values - values
        expected_td = features.T @ weighting @ bellman_error
        w, v = (
            w
            + alpha
            * (expected_td - problem.gamma * (transition_matrix @ features).T @ weighting @ features @ v),
            v + beta * (expected_td - features.T @ weighting @ features @ v),
        )
        history.append(w)
    return np.array(history)


def root_value_error(problem: BairdCounterexample, w: np.ndarray) -> np.ndarray:
    """sqrt(VE(w)) = sqrt( sum_s mu(s) (v(s, w) - v_pi(s))^2 ), for w of shape (8,) or (T, 8)."""
    error = problem.values(w) - problem.true_values()
    return np.sqrt(error**2 @ problem.state_distribution())


def root_projected_bellman_error(problem: BairdCounterexample, w: np.ndarray) -> np.ndarray:
    """sqrt(PBE(w)) = || Pi delta_w ||_mu, for w of shape (8,) or (T, 8).

    delta_w = r_pi + gamma P_pi v_w - v_w is the Bellman error.
    Pi = X (X^T D X)^+ X^T D is the mu-weighted projection onto the span of the features.
    It needs the pseudo-inverse: Baird's eight features of seven states make X^T D X singular.
    """
    features, mu = problem.features, problem.state_distribution()
    weighting = np.diag(mu)
    projection = features @ np.linalg.pinv(features.T @ weighting @ features) @ features.T @ weighting
    values = problem.values(w)
    p_pi = problem.policy_transition_matrix(problem.target_policy)
    bellman_error = problem.policy_rewards(problem.target_policy) + problem.gamma * values @ p_pi.T - values
    projected = bellman_error @ projection.T
    return np.sqrt(projected**2 @ mu)
