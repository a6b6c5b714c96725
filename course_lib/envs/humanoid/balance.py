"""``course/HumanoidBalance-v0``: the course's humanoid standing on flat ground under joint torque control, the
bipedal balancing task of the humanoid control thesis (bachelor's thesis "Neural networks for humanoid robot
control", section 5.5.2, "Maintaining balance"), on which it trained DDPG from scratch.

No walking engine runs here: the 12 leg joints' motors are switched off and the agent's action is the torque on
each joint, so standing still is itself a control problem (the thesis: "trivial in position control setting,
[...] with torque control it becomes more challenging").
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from course_lib.envs.bullet import camera_image, pybullet, quiet_client
from course_lib.envs.humanoid.leg_ik import leg_inverse
from course_lib.envs.humanoid.robot import LEG_JOINTS, SIDES, URDF_PATH, Geometry

GRAVITY = 9.81


def standing_posture(pelvis_height: float = 0.42, geometry: Geometry | None = None) -> np.ndarray:
    """The 12 joint angles (left leg, then right, each in :data:`LEG_JOINTS` order) of the standing posture:
    torso upright with the pelvis centre ``pelvis_height`` above the ground (default 0.42 m, the walking
    engine's standing height: knees slightly bent), each flat foot straight below its hip, for ``geometry``
    (default :class:`Geometry`())."""
    g = geometry or Geometry()
    hips = np.array([g.hip_position(side) for side in range(2)])
    ankles = hips.copy()
    ankles[:, 2] = -(pelvis_height - g.ankle_height)
    q = leg_inverse(hips, ankles, np.broadcast_to(np.eye(3), (2, 3, 3)), g.thigh, g.tibia)
    return q.reshape(12)


class HumanoidBalanceEnv(gym.Env):
    """Keep the humanoid standing by commanding the torques of its 12 leg joints.

    ## Description

    The course's Nao-like humanoid (:mod:`course_lib.envs.humanoid.robot`: 18.2 kg, about 0.87 m tall standing) stands
    on flat ground. Its leg motors are switched off (pybullet's ``VELOCITY_CONTROL`` with force 0) and the
    action sets the torque of each joint, held for one control step of ``dt`` = 0.01 s (the thesis' time step
    on the cart-pole) over ``substeps`` = 4 physics steps of 2.5 ms. Joint limits stay in force; arms and
    head are fixed to the torso. The walking tasks step 0.016 s, but their motors are pybullet's implicit
    position servos; an explicit torque held that long on a 0.5 kg foot makes the ankles chatter, and no
    joint PD controller the course tried stood for a second at 0.016 s, while at 0.01 s one (:class:`StandingPD`)
    stands for the whole episode.

    ## Action Space

    ``Box(-1, 1, (12,), float32)``: the torque of each leg joint in units of its motor's force limit
    ``Geometry.max_torque`` (40, 90, 110, 140, 90, 70 N m for hip yaw, hip roll, hip pitch, knee, ankle pitch,
    ankle roll; times ``torque_scale``, 1 by default), left leg first (joints 0-5), then the right (6-11). The
    standing PD controller's actions stay below 0.08 of the limits, so ``torque_scale`` < 1 spends the action's
    range on the torques that standing uses. An action of the wrong shape, not finite
    or outside [-1, 1] raises ``ValueError`` (as the cart-pole does: clipping silently would hide an agent's
    bug; DDPG clips its noisy actions to the bounds itself).

    ## Observation Space

    ``Box(low, high, (27,), float32)``, the thesis' 27 inputs (its robot had "12 positions, 12 velocities, 3
    accelerometers"):

    | Num | Observation | Unit | Bounds |
    |---|---|---|---|
    | 0-11 | joint angles, in the action's order | rad | the joint limits |
    | 12-23 | joint angular velocities | rad/s | +-``max_joint_speed`` (50) |
    | 24-26 | accelerometer: the torso's proper acceleration in its own frame (x forward, y left, z up) | m/s^2 | +-``max_acceleration`` (100) |

    The accelerometer reads what one fixed at the torso's centre of mass would:
    :math:`R^T (\\dot v + g \\hat z)`, with :math:`\\dot v = (v_t - v_{t-1}) / dt` the finite difference of the
    torso's centre-of-mass velocity over the control step, ``R`` the torso's orientation and g = 9.81 m/s^2,
    so a torso at rest upright reads (0, 0, 9.81) and one in free fall reads 0. It tells the agent which
    way is down. Each entry is clipped to its bounds (a velocity or an impact's acceleration spike can pass
    them; ``info["clipped"]`` says whether any entry was).

    ## Rewards

    The thesis' reward :math:`r_t = dt (1 - 0.1 |a_t|)`, with :math:`|a_t|` read as the mean absolute
    normalised torque :math:`\\frac{1}{12} \\sum_j |a_{t,j}|`: the thesis gives no norm for its 12 outputs;
    the mean keeps the action penalty between 0 and 0.1 as in its one-output cart-pole (a sum would let a
    hard push outweigh staying up), so every step standing earns between 0.9 dt and dt. A step that ends
    the episode by a fall earns -0.1 more ("a negative reward of -0.1 was added to the terminating state").

    ## Starting State

    The :func:`standing_posture` (pelvis 0.42 m above the ground, knees bent 0.78 rad), each joint angle
    perturbed by U(-``init_noise``, ``init_noise``) (0.02 rad) and each joint velocity by
    U(-``10 init_noise``, ``10 init_noise``) rad/s, the torso upright and at rest, lowered until the lower
    foot just touches the ground.

    ## Episode End

    1. Termination (a fall): the torso's centre of mass below ``fall_height`` (0.45 m; 0.59 m when
       standing, so the pelvis has sunk about 0.14 m, into a squat it cannot hold), or the torso tilted more
       than ``fall_tilt`` (0.7 rad, 40 degrees) from the vertical.
    2. Truncation: ``horizon`` steps (1000 steps = 10 s). The thesis states no horizon for balancing (its
       walking episodes lasted 15 s); 10 s is fifty times the robot's fall time under zero torque (about
       0.2 s) and long enough that an agent which survives it has found a stable stance, while an hour of CPU
       still holds hundreds of episodes.

    ``info["height"]`` and ``info["tilt"]`` are the torso's height (m) and tilt (rad) after the step.

    ## Arguments

    | Argument | Default | Meaning | Default from |
    |---|---|---|---|
    | ``dt`` | 0.01 | control step (s) | the thesis' cart-pole step (see Description) |
    | ``substeps`` | 4 | physics steps per control step | the course (as :class:`~course_lib.envs.humanoid.sim.HumanoidSim`) |
    | ``horizon`` | 1000 | steps per episode (10 s) | the course (see Episode End) |
    | ``pelvis_height`` | 0.42 | pelvis height of the start posture (m) | the walking engine's standing height |
    | ``init_noise`` | 0.02 | start noise on the joint angles (rad) | the course |
    | ``fall_height``, ``fall_tilt`` | 0.45, 0.7 | fall thresholds (m, rad) | the course |
    | ``max_joint_speed``, ``max_acceleration`` | 50, 100 | observation bounds (rad/s, m/s^2) | the course |
    | ``friction``, ``spinning_friction`` | 1.0, 0.1 | foot-ground contact | :class:`~course_lib.envs.humanoid.sim.HumanoidSim` |
    | ``torque_scale`` | 1.0 | the torque of an action of 1, as a fraction of each motor's force limit (the reward's ``|a|`` stays in the action's units) | the course |
    | ``render_mode`` | None | None or ``"rgb_array"`` (a side view from pybullet's tiny renderer) | |

    ## Version History

    - v0: first version (pybullet 3.2.7, the course's humanoid URDF).
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(
        self,
        dt: float = 0.01,
        substeps: int = 4,
        horizon: int = 1000,
        pelvis_height: float = 0.42,
        init_noise: float = 0.02,
        fall_height: float = 0.45,
        fall_tilt: float = 0.7,
        max_joint_speed: float = 50.0,
        max_acceleration: float = 100.0,
        friction: float = 1.0,
        spinning_friction: float = 0.1,
        torque_scale: float = 1.0,
        render_mode: str | None = None,
    ):
        positive = {"dt": dt, "substeps": substeps, "horizon": horizon, "pelvis_height": pelvis_height,
                    "fall_height": fall_height, "fall_tilt": fall_tilt, "max_joint_speed": max_joint_speed,
                    "max_acceleration": max_acceleration, "friction": friction, "torque_scale": torque_scale}
        for name, value in positive.items():
            if not value > 0:
                raise ValueError(f"{name} must be positive, got {value}")
        if torque_scale > 1:
            raise ValueError(f"torque_scale is at most 1 (the motors' force limits), got {torque_scale}")
        if init_noise < 0 or spinning_friction < 0:
            raise ValueError(f"init_noise and spinning_friction must be >= 0, got {init_noise}, {spinning_friction}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        g = self.geometry = Geometry()
        if not g.ankle_height < pelvis_height < g.ankle_height + g.thigh + g.tibia:
            raise ValueError(f"pelvis_height must lie between {g.ankle_height} and "
                             f"{g.ankle_height + g.thigh + g.tibia} m (legs reach), got {pelvis_height}")
        self.dt, self.substeps, self.horizon = float(dt), int(substeps), int(horizon)
        self.init_noise, self.fall_height, self.fall_tilt = float(init_noise), float(fall_height), float(fall_tilt)
        self.render_mode = render_mode
        self.max_torque = np.array(g.max_torque * 2) * float(torque_scale)
        self.posture = standing_posture(pelvis_height, g)
        limits = np.array(g.limits * 2)
        speed = np.full(12, max_joint_speed)
        accel = np.full(3, max_acceleration)
        self.observation_space = spaces.Box(np.concatenate([limits[:, 0], -speed, -accel]).astype(np.float32),
                                            np.concatenate([limits[:, 1], speed, accel]).astype(np.float32))
        self.action_space = spaces.Box(-1.0, 1.0, (12,), np.float32)

        c = self.client = quiet_client()
        c.setGravity(0, 0, -GRAVITY)
        c.setPhysicsEngineParameter(fixedTimeStep=self.dt / self.substeps, numSubSteps=0,
                                    deterministicOverlappingPairs=1)
        plane = c.createMultiBody(0, c.createCollisionShape(pybullet.GEOM_PLANE))
        c.changeDynamics(plane, -1, lateralFriction=friction, spinningFriction=spinning_friction)
        self.robot = c.loadURDF(str(URDF_PATH), [0, 0, 1], flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        names = {c.getJointInfo(self.robot, j)[1].decode(): j for j in range(c.getNumJoints(self.robot))}
        self.joints = [names[f"{side}_{joint}"] for side in SIDES for joint in LEG_JOINTS]
        self.feet = [names[f"{side}_ankle_roll"] for side in SIDES]  # the foot links hang from these joints
        for link in range(-1, c.getNumJoints(self.robot)):
            c.changeDynamics(self.robot, link, lateralFriction=friction, spinningFriction=spinning_friction,
                             linearDamping=0, angularDamping=0)
        c.setJointMotorControlArray(self.robot, self.joints, pybullet.VELOCITY_CONTROL, forces=[0.0] * 12)
        self._torso_com = np.array(c.getDynamicsInfo(self.robot, -1)[3])  # base inertial origin, torso frame
        self._empty_world = c.saveState()  # no contacts cached: every reset starts from the same solver state
        self.steps = 0
        self._velocity = np.zeros(3)
        self.obs = np.zeros(27)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        c = self.client
        c.restoreState(self._empty_world)
        q = self.posture + self.np_random.uniform(-self.init_noise, self.init_noise, 12)
        q_dot = self.np_random.uniform(-10 * self.init_noise, 10 * self.init_noise, 12)
        c.resetBasePositionAndOrientation(self.robot, [0, 0, 1], [0, 0, 0, 1])
        for joint, angle, speed in zip(self.joints, q, q_dot):
            c.resetJointState(self.robot, joint, angle, speed)
        lowest = min(c.getAABB(self.robot, foot)[0][2] for foot in self.feet)
        c.resetBasePositionAndOrientation(self.robot, [0, 0, 1 - lowest + 1e-4], [0, 0, 0, 1])
        self.steps = 0
        self._velocity = np.zeros(3)
        height, tilt, clipped = self._observe()
        return self.obs.astype(np.float32), {"height": height, "tilt": tilt, "clipped": clipped}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (12,) or not np.isfinite(a).all() or np.abs(a).max() > 1.0:
            raise ValueError(f"action must be a finite array of shape (12,) in [-1, 1], got {action!r}")
        torques = (a * self.max_torque).tolist()
        for _ in range(self.substeps):  # a TORQUE_CONTROL command lasts one physics step
            self.client.setJointMotorControlArray(self.robot, self.joints, pybullet.TORQUE_CONTROL, forces=torques)
            self.client.stepSimulation()
        self.steps += 1
        height, tilt, clipped = self._observe()
        terminated = bool(height < self.fall_height or tilt > self.fall_tilt)
        truncated = bool(not terminated and self.steps >= self.horizon)
        reward = self.dt * (1.0 - 0.1 * float(np.abs(a).mean())) - (0.1 if terminated else 0.0)
        info = {"height": height, "tilt": tilt, "clipped": clipped}
        return self.obs.astype(np.float32), float(reward), terminated, truncated, info

    def _observe(self) -> tuple[float, float, bool]:
        """Read joints and torso into ``self.obs``; return the torso's height, tilt and whether any entry of
        the observation was clipped."""
        c = self.client
        states = c.getJointStates(self.robot, self.joints)
        position, orientation = c.getBasePositionAndOrientation(self.robot)
        velocity = np.array(c.getBaseVelocity(self.robot)[0])
        rotation = np.array(c.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        acceleration = (velocity - self._velocity) / self.dt if self.steps else np.zeros(3)
        self._velocity = velocity
        proper = rotation.T @ (acceleration + np.array([0.0, 0.0, GRAVITY]))
        raw = np.concatenate([[s[0] for s in states], [s[1] for s in states], proper])
        self.obs = np.clip(raw, self.observation_space.low, self.observation_space.high)
        tilt = math.acos(max(-1.0, min(1.0, rotation[2, 2])))  # torso z axis against the vertical
        return float(position[2]), tilt, bool((self.obs != raw).any())

    def render(self, width: int = 320, height: int = 240):
        """An RGB side view (height, width, 3) uint8 of the robot, from pybullet's tiny renderer."""
        if self.render_mode != "rgb_array":
            return None
        x, y, _ = self.client.getBasePositionAndOrientation(self.robot)[0]
        return camera_image(self.client, (x, y, 0.4), distance=1.8, yaw=60, pitch=-10, width=width, height=height,
                            fov=50)

    def close(self) -> None:
        if getattr(self, "client", None) is not None:
            self.client.disconnect()
            self.client = None


class StandingPD:
    """A baseline :class:`~course_lib.training.Policy` for :class:`HumanoidBalanceEnv`: a joint-space PD
    controller towards the standing posture, :math:`\\tau_j = k_{p,j} (q^*_j - q_j) - k_{d,j} \\dot q_j`,
    divided by each joint's force limit and clipped to [-1, 1].

    The gains (N m/rad and N m s/rad for hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll, both
    legs alike) are stiff in pitch, where the body's weight loads the joints, and soft in yaw and roll, whose
    light links an explicit torque held for a control step would set chattering. It stands the whole
    episode from every start the course tried; the agent gets no such model. ``torque_scale`` is the task's
    (:class:`HumanoidBalanceEnv`'s): the same torques in that task's action units, :math:`\tau_j` divided by
    ``torque_scale`` times the force limit.
    """

    batched = True
    KP = (20.0, 20.0, 100.0, 100.0, 100.0, 20.0)
    KD = (0.1, 0.3, 1.0, 0.5, 0.5, 0.2)

    def __init__(self, pelvis_height: float = 0.42, torque_scale: float = 1.0):
        if not 0 < torque_scale <= 1:
            raise ValueError(f"torque_scale must lie in (0, 1] as the task's does, got {torque_scale}")
        g = Geometry()
        self.posture = standing_posture(pelvis_height, g)
        self.kp, self.kd = np.array(self.KP * 2), np.array(self.KD * 2)
        self.max_torque = np.array(g.max_torque * 2) * float(torque_scale)

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        torque = self.kp * (self.posture - obs[..., :12]) - self.kd * obs[..., 12:24]
        return np.clip(torque / self.max_torque, -1.0, 1.0).astype(np.float32)


__all__ = ["HumanoidBalanceEnv", "StandingPD", "standing_posture"]
