"""The benchmark keeper policies of the keepaway literature, as objects a learner can run on ``KeepawayEnv``.

From Stone, Sutton & Kuhlmann (2005) as the keepaway thesis ("Deep Reinforcement Learning in Keepaway Soccer",
Section 4.4.3) lists them, with the published 3 vs 2 hold times (20 m x 20 m region):

| policy | rule | hold time |
|---|---|---|
| Always Hold | always HoldBall | 2.9 +- 1.0 s |
| Random | each macro-action with probability 1/K | 5.3 +- 1.8 s |
| Hand-coded | no taker within 10 m: HoldBall; else pass to a teammate in a better position whose pass is likely to succeed; else HoldBall | 13.3 +- 8.3 s |

The hand-coded policy judges "better position" and "likely to succeed" as the standardized keepaway framework
does (``HandCodedAgent.cc``): teammate k scores ``dist_weight * min_j dist(Kk, Tj) + min_j ang(Kk, K1, Tj)``
(metres, degrees), holding scores ``hold_score``, and the best score wins (the 2005 paper used a pass evaluator
trained with C4.5 instead). The hold threshold comes in two versions: 10 m in the 2005 paper, the rule behind the
published 13.3 s (:data:`HOLD_DISTANCE_PAPER`, policy name ``"hand_coded"``), and 5 m in the framework 0.6's
``HandCodedAgent.cc`` (:data:`HOLD_DISTANCE_FRAMEWORK`, ``"hand_coded_5m"``), for which no figure is published.
Every policy reads only the observation, so it sees the perception noise a learner sees; the hand-coded rule
multiplies a scaled observation back to metres and degrees (``obs_scale``). ``HandCoded.for_env(env)`` (and
``make_policy``) takes the environment's scale; a Hand-coded policy refuses an observation that cannot be of the
kind it was built for (``ValueError``): a scaled one (every value at most :data:`SCALED_LOOKING`) reaching a policy
for raw ones, or a raw one (some value above :data:`SCALED_MAX`) reaching a policy for scaled ones. Without this
check a policy for raw values read every scaled taker distance as under a metre and always held the ball.

Each follows the course's policy contract (``course_lib.contract.Policy``): ``act(obs, explore=False)`` returns
the action for one observation; these are fixed policies, so they ignore ``explore``.
``RandomPolicy``, the one with internal randomness, also has ``reset(seed=None)``.
"""

from __future__ import annotations

import numpy as np

from course_lib.contract import Policy
from course_lib.envs.keepaway.state import StateLayout
from course_lib.episode import rollout

PUBLISHED_HOLD_TIMES = {"always_hold": (2.9, 1.0), "random": (5.3, 1.8), "hand_coded": (13.3, 8.3)}
HOLD_DISTANCE_PAPER = 10.0       # Stone, Sutton & Kuhlmann (2005): hold while no taker is within 10 m
HOLD_DISTANCE_FRAMEWORK = 5.0    # the keepaway framework 0.6, HandCodedAgent.cc: WB_dist_to_T[0] > 5
POLICY_NAMES = ("always_hold", "random", "hand_coded", "hand_coded_5m")
# Scaled observations lie in [0, high / obs_scale]: the scale of each block is the power of two nearest (in log
# scale) to region_size / sqrt(2) (centre distances, high = 2 sqrt(2) region_size: ratio at most 4 sqrt(2)),
# region_size sqrt(2) (distances, ratio at most 2 sqrt(2)) or 180 degrees (128: ratio 1.41), so no scaled value
# exceeds 4 sqrt(2) = 5.66 in any region.
SCALED_MAX = 4.0 * 2.0 ** 0.5
# A raw observation with every value at most 2 (every player within 2 m of the centre and of K1, every open angle
# under 2 degrees) does not happen in play; a scaled one always has its values at most 1.42 inside the region.
SCALED_LOOKING = 2.0


class AlwaysHold:
    """Always Hold: action 0 (HoldBall) at every decision point."""

    def act(self, obs: np.ndarray, explore: bool = False) -> int:
        """0 (HoldBall), whatever ``obs``; ``explore`` is ignored."""
        return 0


class RandomPolicy:
    """Random: each of the K macro-actions with probability 1/K.

    Args:
        n_actions: K, the number of keepers (``env.action_space.n``).
        seed: seed of the policy's own generator.
    """

    def __init__(self, n_actions: int, seed: int | None = None) -> None:
        if n_actions < 1:
            raise ValueError(f"n_actions must be >= 1, got {n_actions}")
        self.n_actions = n_actions
        self.rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray, explore: bool = False) -> int:
        """A uniformly random macro-action, whatever ``obs``; ``explore`` is ignored."""
        return int(self.rng.integers(self.n_actions))

    def reset(self, seed: int | None = None) -> None:
        """Re-seed the policy's generator with ``seed``; None keeps its stream going (as ``env.reset`` does)."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)


class HandCoded:
    """Hand-coded: hold while no taker is within ``hold_distance``; otherwise pass to the best-scoring teammate if
    its score beats ``hold_score``, else hold (see the module docstring for the score).

    Args:
        layout: the state layout of the environment (``env.layout``).
        hold_distance: hold whenever the nearest taker is farther than this, metres: 10 in Stone et al. (2005),
            whose rule the published 13.3 s measures; 5 in the keepaway framework 0.6 (``HandCodedAgent.cc``).
        hold_score: the score of holding, alpha (90, the keepaway framework).
        dist_weight: metres-to-degrees weight of the teammate's distance to its nearest taker, beta (4, the
            keepaway framework).
        obs_scale: what the environment divided each state variable by (``env.obs_scale``); None: the
            observations are raw (metres and degrees), as with a scale of ones (``scale_obs=False``). The rule
            multiplies them back, exactly (powers of two). :meth:`for_env` takes it from the environment.

    Raises:
        ValueError (from :meth:`act`): an observation of the other kind (see the module docstring).
    """

    def __init__(self, layout: StateLayout, hold_distance: float = HOLD_DISTANCE_PAPER, hold_score: float = 90.0,
                 dist_weight: float = 4.0, obs_scale: np.ndarray | None = None) -> None:
        if not hold_distance >= 0:
            raise ValueError(f"hold_distance must be >= 0 metres, got {hold_distance!r}")
        if obs_scale is not None and np.shape(obs_scale) != (layout.size,):
            raise ValueError(f"obs_scale must have shape ({layout.size},), got {np.shape(obs_scale)}")
        if obs_scale is not None and np.all(np.asarray(obs_scale) == 1.0):
            obs_scale = None   # a scale of ones (scale_obs=False): raw observations
        self.obs_scale = None if obs_scale is None else np.asarray(obs_scale, dtype=np.float64)
        self._scale = None if obs_scale is None else self.obs_scale.tolist()
        self.layout = layout
        self.hold_distance = hold_distance
        self.hold_score = hold_score
        self.dist_weight = dist_weight

    @classmethod
    def for_env(cls, env, hold_distance: float = HOLD_DISTANCE_PAPER, hold_score: float = 90.0,
                dist_weight: float = 4.0) -> HandCoded:
        """The rule for a ``KeepawayEnv`` (or a wrapper of one): its state layout and its observation scale."""
        base = getattr(env, "unwrapped", env)
        return cls(base.layout, hold_distance, hold_score, dist_weight, obs_scale=getattr(base, "obs_scale", None))

    def act(self, obs: np.ndarray, explore: bool = False) -> int:
        """The hand-coded rule's macro-action for one observation of shape ``(layout.size,)``; ``explore`` is
        ignored."""
        obs = np.asarray(obs)
        if obs.shape != (self.layout.size,):
            raise ValueError(f"expected an observation of shape ({self.layout.size},), got {obs.shape}")
        x = obs.tolist()  # plain floats: cheaper than numpy for a dozen values, and the same doubles
        top = max(x)
        if self._scale is not None:
            if top > SCALED_MAX:
                raise ValueError(f"this HandCoded reads scaled observations (obs_scale given), but this one has a "
                                 f"value {top:g} > {SCALED_MAX:.2f}, so it looks raw (metres, degrees): build the "
                                 f"policy with HandCoded.for_env(env), or HandCoded(layout) for raw observations")
            x = [v * s for v, s in zip(x, self._scale)]
        elif top <= SCALED_LOOKING:
            raise ValueError(f"this HandCoded reads raw observations (metres, degrees; no obs_scale), but every value "
                             f"of this one is <= {SCALED_LOOKING:g}, so it looks scaled: build the policy with "
                             f"HandCoded.for_env(env) or pass obs_scale=env.obs_scale")
        layout = self.layout
        if min(x[layout.taker_dist]) > self.hold_distance:
            return 0
        w = self.dist_weight
        scores = [w * d + a for d, a in zip(x[layout.open_dist], x[layout.open_angle])]
        best = max(range(len(scores)), key=scores.__getitem__)  # the first best, as numpy's argmax
        return best + 1 if scores[best] > self.hold_score else 0


def make_policy(name: str, env, seed: int | None = None) -> Policy:
    """A benchmark policy by name for a ``KeepawayEnv``: ``"always_hold"``, ``"random"``, ``"hand_coded"`` (the
    paper's 10 m hold threshold) or ``"hand_coded_5m"`` (the framework's 5 m)."""
    base = getattr(env, "unwrapped", env)
    if name == "always_hold":
        return AlwaysHold()
    if name == "random":
        return RandomPolicy(base.action_space.n, seed)
    if name in ("hand_coded", "hand_coded_5m"):
        return HandCoded.for_env(base, HOLD_DISTANCE_PAPER if name == "hand_coded" else HOLD_DISTANCE_FRAMEWORK)
    raise ValueError(f"unknown policy {name!r}; expected one of {list(POLICY_NAMES)}")


def hold_times(env, policy: Policy, episodes: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Run ``episodes`` greedy episodes of ``policy`` (:func:`course_lib.episode.rollout`) and return hold times
    (s) and end causes.

    The first episode resets the environment with ``seed``, the others with no seed, so that the episodes follow
    one another as in one game of the server (the players keep their body directions, see ``KeepawayEnv``);
    a policy with a ``reset`` method gets ``reset(seed)`` before the first episode and ``reset(None)`` (go on)
    before each of the others, as rollout gives it.

    Returns:
        (hold_times, end_causes): float array of shape (episodes,), and a str array of "o", "t" or "" (truncated).
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    ends = [rollout(policy, env, seed if e == 0 else None).final_info for e in range(episodes)]
    return (np.array([end["hold_time"] for end in ends], dtype=float),
            np.array([end["end_cause"] or "" for end in ends], dtype="<U1"))
