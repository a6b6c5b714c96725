"""Keepaway 3 vs 2 (K vs K-1): a soccer-server-style simulator, the players' skills and the benchmark policies.

Modules: ``physics`` (movement model, commands, stamina, collisions), ``perception`` (the server's visual sensor
and each player's world model), ``region`` (start formation and referee),
``prediction`` (the ball's predicted path and each player's interception time), ``skills`` (HoldBall, PassBall,
GoToBall, GetOpen, BlockPass, Receive and the taker policy), ``congestion``
(GetOpen's crowding of the region, for several views at once), ``state`` (the learner's state variables, and
their formulas as pure functions), ``policies`` (Always Hold, Random, Hand-coded) and ``env`` (``KeepawayEnv``, the
gymnasium environment ``course/Keepaway-v2``) with ``drawing`` (its picture). The world models' and the ball
prediction's arithmetic is compiled with numba (``perception_kernels``, ``prediction_kernels``, on
``float_kernels``' CPython-exact hypot and x ** 2): the first use on a machine compiles it, about 6 CPU seconds,
and numba's cache keeps it for later processes.
"""

from course_lib.envs.keepaway.env import KeepawayEnv
from course_lib.envs.keepaway.physics import ServerParams
from course_lib.envs.keepaway.policies import (
                                               HOLD_DISTANCE_FRAMEWORK,
                                               HOLD_DISTANCE_PAPER,
                                               POLICY_NAMES,
                                               PUBLISHED_HOLD_TIMES,
                                               AlwaysHold,
                                               HandCoded,
                                               RandomPolicy,
                                               hold_times,
                                               make_policy,
)
from course_lib.envs.keepaway.state import StateLayout

__all__ = ["HOLD_DISTANCE_FRAMEWORK", "HOLD_DISTANCE_PAPER", "POLICY_NAMES", "PUBLISHED_HOLD_TIMES", "AlwaysHold",
           "HandCoded", "KeepawayEnv", "RandomPolicy", "ServerParams", "StateLayout", "hold_times", "make_policy"]
