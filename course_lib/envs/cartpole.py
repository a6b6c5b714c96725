"""``course/CartPoleSwingUp-v0`` and ``course/CartPoleBalance-v0``: a cart-pole simulated in pybullet, the
continuous-control tasks of the humanoid control thesis (Silvestr Stanko, bachelor's thesis "Neural networks
for humanoid robot control", Czech Technical University in Prague, 2016, section 5.5.1), on which it trained
DDPG.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from course_lib.envs.bullet import pybullet, quiet_client

TASKS = ("swing_up", "balance")


def cartpole_urdf(cart_mass: float, pole_mass: float, pole_length: float) -> str:
    """A cart on a prismatic rail joint (x) carrying a uniform pole on a revolute joint (about y)."""
    pole_inertia = pole_mass * pole_length**2 / 12.0  # a thin rod about its centre
    return f"""<?xml version="1.0"?>
<robot name="cartpole">
  <link name="rail"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <link name="cart">
    <inertial><mass value="{cart_mass}"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="rail_to_cart" type="prismatic">
    <parent link="rail"/><child link="cart"/><axis xyz="1 0 0"/>
    <limit effort="1000" lower="-100" upper="100" velocity="100"/>
  </joint>
  <link name="pole">
    <inertial><origin xyz="0 0 {pole_length / 2}"/><mass value="{pole_mass}"/>
      <inertia ixx="{pole_inertia}" ixy="0" ixz="0" iyy="{pole_inertia}" iyz="0" izz="1e-6"/></inertial>
  </link>
  <joint name="cart_to_pole" type="continuous">
    <parent link="cart"/><child link="pole"/><axis xyz="0 1 0"/>
  </joint>
</robot>
"""


class CartPoleEnv(gym.Env):
    """Balance a pole on a cart, or swing it up from hanging and then balance it, by pushing the cart.

    ## Description

    A cart of mass ``cart_mass`` moves on a horizontal rail; a uniform pole of mass ``pole_mass`` and length
    ``pole_length`` hangs from a frictionless hinge on it.
    The agent pushes the cart with a horizontal force; pybullet integrates the rigid-body dynamics with
    ``substeps`` physics steps per control step of ``dt`` = 0.01 s (the thesis' time step).
    ``task="swing_up"`` starts with the pole hanging down: the agent must pump energy into it, swing it up and
    keep it upright; ``task="balance"`` starts near upright.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: the force on the cart in units of ``force_max`` (N), so the thesis' action
    penalty ``0.1 |a|`` is at most 0.1. An action of the wrong shape, not finite or outside [-1, 1] raises
    ``ValueError``.

    ## Observation Space

    ``Box(-inf, inf, (4,), float32)``, the thesis' state:

    | Num | Observation | Unit |
    |---|---|---|
    | 0 | d: cart position on the rail | m |
    | 1 | d_dot: cart velocity | m/s |
    | 2 | theta: pole angle from upright, wrapped to [-pi, pi] | rad |
    | 3 | theta_dot: pole angular velocity | rad/s |

    With ``observe_velocities=False`` the observation is ``(d, theta)`` only (``Box`` of shape ``(2,)``): the
    velocities are hidden and a policy needs memory to act well (lesson 08's recurrent actor).

    ## Rewards

    The thesis' reward, :math:`r_t = dt (|\\phi| - 0.1 |a_t| - 0.1 |d|)`, and -``early_end_penalty`` (the
    thesis' 0.1) added on a step that ends the episode early.
    The thesis does not define phi beyond "theta normalized between -pi and pi to ease the reward
    calculation". With theta measured from upright, ``|theta|`` would pay most for a hanging pole, so the
    course reads phi as the angle from the hanging position, :math:`|\\phi| = \\pi - |\\theta|`: the upright
    pole earns the most (``dt pi`` per step), the hanging one nothing.

    ## Starting State

    Swing-up: the cart at rest at d = 0 and the pole hanging (theta = pi), each of the four variables
    perturbed by U(-0.05, 0.05), the angle by U(-``angle_spread``, ``angle_spread``) (0.05 rad by default;
    ``angle_spread = pi`` starts the pole at any angle, a training distribution of start states that visits
    the upright pole from the first episode).
    Balance: the same perturbation around upright (theta = 0).

    ## Episode End

    1. Termination: the cart leaves its track, ``|d| > track_limit``; for balance also the pole falls,
       ``|theta| > fall_angle``.
    2. Truncation: ``horizon`` steps have passed (2000 steps = 20 s, the thesis' episode).

    ``info["upright"]`` says whether ``|theta| < fall_angle`` after the step.

    ## Arguments

    | Argument | Default | Meaning | Default from |
    |---|---|---|---|
    | ``task`` | ``"swing_up"`` | ``"swing_up"`` or ``"balance"`` | the thesis' two tasks |
    | ``dt`` | 0.01 | control step (s) | the thesis |
    | ``horizon`` | 2000 | steps per episode (20 s) | the thesis |
    | ``force_max`` | 10.0 | force of the action 1 (N) | the course (Gymnasium's CartPole pushes with 10 N) |
    | ``cart_mass``, ``pole_mass``, ``pole_length`` | 1.0, 0.1, 1.0 | kg, kg, m | Gymnasium's CartPole |
    | ``track_limit`` | 2.4 | largest \\|d\\| before the episode ends (m) | Gymnasium's CartPole |
    | ``fall_angle`` | 0.21 | largest \\|theta\\| in balance (rad, 12 degrees) | Gymnasium's CartPole |
    | ``substeps`` | 4 | physics steps per control step | the course |
    | ``observe_velocities`` | True | observe (d, d_dot, theta, theta_dot), or (d, theta) only | the course |
    | ``early_end_penalty`` | 0.1 | subtracted from the reward of a step that ends the episode early | the thesis |
    | ``angle_spread`` | 0.05 | half-width of the start angle's perturbation (rad, at most pi) | the course |
    | ``render_mode`` | None | None or ``"rgb_array"`` (a side view drawn with numpy) | |

    ## Version History

    - v0: first version (pybullet 3.2.7, the course's own URDF with a uniform pole).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(
        self,
        task: str = "swing_up",
        dt: float = 0.01,
        horizon: int = 2000,
        force_max: float = 10.0,
        cart_mass: float = 1.0,
        pole_mass: float = 0.1,
        pole_length: float = 1.0,
        track_limit: float = 2.4,
        fall_angle: float = 0.21,
        substeps: int = 4,
        observe_velocities: bool = True,
        early_end_penalty: float = 0.1,
        angle_spread: float = 0.05,
        render_mode: str | None = None,
    ):
        if task not in TASKS:
            raise ValueError(f"task must be one of {TASKS}, got {task!r}")
        positive = dict(dt=dt, horizon=horizon, force_max=force_max, cart_mass=cart_mass, pole_mass=pole_mass,
                        pole_length=pole_length, track_limit=track_limit, fall_angle=fall_angle, substeps=substeps)
        for name, value in positive.items():
            if not value > 0:
                raise ValueError(f"{name} must be positive, got {value}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if not early_end_penalty >= 0:
            raise ValueError(f"early_end_penalty must be >= 0, got {early_end_penalty}")
        if not 0 <= angle_spread <= math.pi:
            raise ValueError(f"angle_spread must lie in [0, pi], got {angle_spread}")
        self.angle_spread = float(angle_spread)
        self.early_end_penalty = float(early_end_penalty)
        self.task, self.dt, self.horizon, self.force_max = task, float(dt), int(horizon), float(force_max)
        self.pole_length, self.track_limit, self.fall_angle = float(pole_length), float(track_limit), float(fall_angle)
        self.substeps, self.render_mode = int(substeps), render_mode
        self.observed = [0, 1, 2, 3] if observe_velocities else [0, 2]
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (len(self.observed),), np.float32)
        self.client = quiet_client()
        self.client.setGravity(0, 0, -9.81)
        self.client.setTimeStep(self.dt / self.substeps)
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "cartpole.urdf"
            path.write_text(cartpole_urdf(cart_mass, pole_mass, pole_length), encoding="utf-8")
            self.body = self.client.loadURDF(str(path), useFixedBase=True)
        for joint in (0, 1):  # no motors and no damping: the pushing force is the only input
            self.client.setJointMotorControl2(self.body, joint, pybullet.VELOCITY_CONTROL, force=0)
            self.client.changeDynamics(self.body, joint, linearDamping=0, angularDamping=0, jointDamping=0)
        self.steps = 0
        self.state = np.zeros(4)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        d, d_dot, theta, theta_dot = self.np_random.uniform(-0.05, 0.05, size=4)
        theta = theta * (self.angle_spread / 0.05) + (math.pi if self.task == "swing_up" else 0.0)
        # the hinge turns about +y, so a positive angle tips the pole towards +x: theta is the hinge's angle
        self.client.resetJointState(self.body, 0, d, d_dot)
        self.client.resetJointState(self.body, 1, theta, theta_dot)
        self.steps = 0
        self._read_state()
        return self._observation(), {"upright": bool(abs(self.state[2]) < self.fall_angle)}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (1,) or not np.isfinite(a).all() or abs(a[0]) > 1.0:
            raise ValueError(f"action must be a finite array of shape (1,) in [-1, 1], got {action!r}")
        force = float(a[0]) * self.force_max
        for _ in range(self.substeps):
            self.client.setJointMotorControl2(self.body, 0, pybullet.TORQUE_CONTROL, force=force)
            self.client.stepSimulation()
        self.steps += 1
        self._read_state()
        d, _, theta, _ = self.state
        off_track = abs(d) > self.track_limit
        fell = self.task == "balance" and abs(theta) > self.fall_angle
        terminated = bool(off_track or fell)
        truncated = bool(not terminated and self.steps >= self.horizon)
        reward = self.dt * ((math.pi - abs(theta)) - 0.1 * abs(a[0]) - 0.1 * abs(d)) - (self.early_end_penalty if terminated else 0.0)
        info = {"upright": bool(abs(theta) < self.fall_angle), "off_track": off_track}
        return self._observation(), float(reward), terminated, truncated, info

    def _observation(self) -> np.ndarray:
        return self.state[self.observed].astype(np.float32)

    def _read_state(self) -> None:
        (d, d_dot, *_), (theta, theta_dot, *_) = self.client.getJointStates(self.body, [0, 1])
        self.state = np.array([d, d_dot, math.atan2(math.sin(theta), math.cos(theta)), theta_dot])

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return draw_cartpole(self.state, self.pole_length, self.track_limit)

    def close(self) -> None:
        if getattr(self, "client", None) is not None:
            self.client.disconnect()
            self.client = None


def draw_cartpole(state: np.ndarray, pole_length: float, track_limit: float, size: tuple[int, int] = (200, 400)):
    """A side view (height x width x 3, uint8): the track and its ends, the cart (blue) and the pole
    (orange)."""
    height, width = size
    scale = width / (2 * track_limit + 2 * pole_length + 0.4)
    img = np.full((height, width, 3), 245, dtype=np.uint8)
    ground = int(height * 0.7)
    img[ground : ground + 2, :] = 90
    for end in (-track_limit, track_limit):
        x = int(width / 2 + end * scale)
        img[ground - 12 : ground, max(x - 1, 0) : x + 1] = (200, 40, 40)
    d, _, theta, _ = state
    cx, cy = width / 2 + d * scale, ground - 10
    img[int(cy - 8) : int(cy + 8), int(max(cx - 20, 0)) : int(min(cx + 20, width))] = (40, 80, 200)
    for t in np.linspace(0.0, 1.0, 200):
        px = int(cx + t * pole_length * scale * math.sin(theta))
        py = int(cy - t * pole_length * scale * math.cos(theta))
        if 0 <= py < height - 2 and 0 <= px < width - 2:
            img[py : py + 3, px : px + 3] = (230, 130, 30)
    return img


__all__ = ["CartPoleEnv", "TASKS", "cartpole_urdf", "draw_cartpole"]
