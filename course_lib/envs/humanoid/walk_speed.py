"""``course/HumanoidWalkSpeed-v0``: the constant-speed walker, the warm-up task of the humanoid racing thesis.

Muzio, *Deep Reinforcement Learning Applied to Humanoid Robots* (bachelor's thesis, ITA, 2017), section 5.5.1.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from course_lib.envs.humanoid.sim import TorsoState
from course_lib.envs.humanoid.task import HumanoidTaskConfig, HumanoidTaskEnv
from course_lib.envs.humanoid.walking import WalkingParams


class HumanoidWalkSpeedEnv(HumanoidTaskEnv):
    """Walk forward at a reference speed by choosing the walking engine's forward command.

    ## Description

    The constant-speed walker, the warm-up task of the humanoid racing thesis (section 5.5.1): the robot must
    walk forward at the reference speed ``v_ref`` for a whole episode without falling.
    The course's Nao-like humanoid (:mod:`course_lib.envs.humanoid.robot`) walks in pybullet under the ZMP
    walking engine of :mod:`course_lib.envs.humanoid.walking`; the agent only chooses the forward speed
    command.
    One step lasts 0.016 s, the SimSpark step of the thesis.
    The engine bounds the acceleration, so a new command takes a few walking steps to show in the speed.
    v0 walks on the engine's first version (``WalkingParams.first_version()``, unless ``config.walking`` says
    otherwise), on which the committed PPO policies of ``course_lib/results/ppo_walkspeed`` were trained; the
    racing task uses the current engine, which plans its footsteps a step ahead and corrects heading slip.

    ## Action Space

    ``Box(low, high, (1,), float32)``:

    | Num | Action | Min | Max |
    |---|---|---|---|
    | 0 | u_x: commanded forward speed (m/s) | -0.3 | 0.8 |

    The bounds are the walking engine's u_x limits (the default of :class:`WalkingParams` is shown).
    With ``normalized_actions=True`` the action space is [-1, 1] instead and u_x = -0.3 + 0.55 (a + 1) (see
    :class:`~course_lib.envs.humanoid.task.HumanoidTaskEnv`). An action outside the action space is clipped to
    it (with ``strict=True`` it raises ``ValueError``); one of the wrong shape or not finite raises
    ``ValueError``.

    ## Observation Space

    ``Box(-2, 2, (1,), float32)`` (``Box(-1, 1, (1,), float32)`` with ``scale_observations=True``: v_x / 2):

    | Num | Observation | Min | Max |
    |---|---|---|---|
    | 0 | v_x: forward (world x) speed of the torso (m/s) | -2 | 2 |

    The speed is a finite difference of the ground-truth pose, smoothed by a low-pass filter as the thesis
    smooths it (section 5.5); the filter's time constant is 0.2 s by default (see
    :mod:`course_lib.envs.humanoid.sim`).

    ## Rewards

    The thesis' reward (section 5.5.1): r = 1[|v_ref - v_x| < epsilon] - fall_penalty 1[fell].
    ``info["close_to_ref"]`` says whether the first term was earned; ``info["reward_terms"]`` holds the two
    terms, ``speed`` and ``fall`` (they sum to the reward).

    ## Starting State

    The robot stands at the origin facing +x, in the same settled standing posture every episode (speed 0),
    and its walking engine has started.
    The seed of ``reset`` draws the engine's per-walk bias and its footstep placement noise, and the
    directions of the pushes if ``config`` asks for them.

    ## Episode End

    The episode ends if any one of the following occurs:

    1. Termination: the robot falls: its torso's centre of mass is below ``config.fall_height``.
    2. Truncation: the episode has lasted ``config.horizon`` steps (2000, the thesis' T).

    ``info`` holds ``close_to_ref``, ``reward_terms``, ``fell`` and the torso's position, yaw, filtered velocity
    (v_x, v_y, v_theta) and tilt.

    ## Arguments

    | Argument | Default | Meaning | Default from |
    |---|---|---|---|
    | ``v_ref`` | 0.5 | reference speed (m/s) | the course |
    | ``epsilon`` | 0.05 | tolerance of the speed reward (m/s) | the course |
    | ``fall_penalty`` | 100.0 | subtracted on the step the robot falls | the thesis |
    | ``strict`` | False | raise ``ValueError`` on actions outside the action space instead of clipping | |
    | ``normalized_actions`` | False | an action in [-1, 1] mapped onto the u_x limits | |
    | ``scale_observations`` | False | v_x / 2, in [-1, 1] | |
    | ``config`` | ``HumanoidTaskConfig()`` | horizon, fall height, pushes, walking engine, simulation | |
    | ``render_mode`` | None | None or ``"rgb_array"`` (a chase-camera image) | |

    The thesis is Muzio, *Deep Reinforcement Learning Applied to Humanoid Robots* (bachelor's thesis, ITA,
    2017); its reward has the fall penalty 100 but gives no v_ref or epsilon.
    The course's defaults, 0.5 m/s and 0.05 m/s, ask for a speed in the middle of the walk's range with a
    tolerance about twice the filtered speed's step-to-step wobble (std 0.03 m/s at constant command).
    The shared settings go in ``config``, for example
    ``HumanoidWalkSpeedEnv(v_ref=0.3, config=HumanoidTaskConfig(horizon=500))``.

    ## Version History

    - v0: first version: the thesis' constant-speed walker on the course's pybullet humanoid and ZMP walking
      engine, with the course's v_ref and epsilon; out-of-range actions are clipped (``strict`` keeps the
      error), the observation has finite bounds.
    """

    def __init__(self, *, v_ref: float = 0.5, epsilon: float = 0.05, fall_penalty: float = 100.0,
                 strict: bool = False, normalized_actions: bool = False, scale_observations: bool = False,
                 config: HumanoidTaskConfig | None = None, render_mode: str | None = None) -> None:
        if not epsilon > 0:
            raise ValueError(f"epsilon must be positive (m/s), got {epsilon}")
        super().__init__(strict=strict, normalized_actions=normalized_actions,
                         scale_observations=scale_observations, config=config, render_mode=render_mode)
        self.v_ref, self.epsilon, self.fall_penalty = v_ref, epsilon, fall_penalty
        self._make_spaces([0], obs_low=[-2.0], obs_high=[2.0])

    @staticmethod
    def default_walking() -> WalkingParams:
        """v0 walks on the engine's first version, which its committed PPO policies were trained on."""
        return WalkingParams.first_version()

    def _command(self, command: np.ndarray) -> np.ndarray:
        return np.array([command[0], 0.0, 0.0])

    def _observe(self, state: TorsoState) -> np.ndarray:
        return state.velocity[:1].copy()

    def _reward(self, state: TorsoState, command: np.ndarray,
                fell: bool) -> tuple[float, bool, dict[str, Any]]:
        close = float(abs(self.v_ref - state.velocity[0]) < self.epsilon)
        terms = {"speed": close, "fall": -self.fall_penalty * fell}
        return sum(terms.values()), False, {"close_to_ref": bool(close), "reward_terms": terms}
