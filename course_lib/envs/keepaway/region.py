"""The keepaway region and its referee: the start formation and the two ways an episode ends.

Follows the keepaway mode of the RoboCup soccer server (its ``KeepawayRef``), which the keepaway thesis
("Deep Reinforcement Learning in Keepaway Soccer", master's thesis) ran:

* Start: the takers start in the bottom-left corner; the keepers take the other three corners (top-left,
  top-right, bottom-right) in an order that starts at a random corner; keepers beyond three start near the centre.
  Each corner position is drawn uniformly within 3 m of the corner (1 m of the centre for extra keepers). The ball
  lies 4 m in from the top-left corner along both sides. Players keep their body directions from the previous
  episode (the server's ``Player::place`` sets only position and velocity); a new game draws them at random.
* End "o": the ball leaves the region.
* End "t": the takers win the ball. As in the server, each cycle in which some taker is within kickable distance
  of the ball adds one to a counter; a cycle in which only keepers are within kickable distance resets it; a cycle
  with nobody near the ball leaves it unchanged. The episode ends at the first check that finds the counter at
  ``turnover_time`` (the server's ``TURNOVER_TIME = 4``), that is one cycle after the fourth count, as in the
  server. A taker alone at the ball for 4 cycles therefore always ends it.
"""

from __future__ import annotations

import math

import numpy as np

from course_lib.envs.keepaway.physics import Simulator

OUT, TAKEN = "o", "t"


class Referee:
    """The region, the start formation and the end-of-episode rules.

    Args:
        length: region size along x in metres (20 in the standard task; 15, 25, 30 also appear in the literature).
        width: region size along y in metres.
        n_keepers: number of keepers K (players 0..K-1 of the simulator).
        n_takers: number of takers (players K..K+T-1).
        kickable_area: the distance within which a player controls the ball (``ServerParams.kickable_area``).
        turnover_time: cycles of taker control that end the episode (4 in the server).
    """

    def __init__(self, length: float, width: float, n_keepers: int, n_takers: int, kickable_area: float,
                 turnover_time: int = 4) -> None:
        if not (length > 0 and width > 0):
            raise ValueError(f"region size must be positive, got {length} x {width}")
        if n_keepers < 2 or n_takers < 1:
            raise ValueError(f"need at least 2 keepers and 1 taker, got {n_keepers} keepers, {n_takers} takers")
        if turnover_time < 1:
            raise ValueError(f"turnover_time must be >= 1, got {turnover_time}")
        self.length, self.width = float(length), float(width)
        self.half_x, self.half_y = self.length / 2.0, self.width / 2.0
        self.n_keepers, self.n_takers = n_keepers, n_takers
        self.kickable_area = float(kickable_area)
        self.turnover_time = int(turnover_time)
        self.take_time = 0

    def reset(self, sim: Simulator, rng: np.random.Generator, bodies: list[float] | None = None) -> None:
        """Place the players and the ball in the start formation and clear the counter.

        Args:
            sim: the simulator to set up.
            rng: draws the positions (and the body directions when ``bodies`` is None).
            bodies: each player's body direction in radians, kept from the previous episode as the server's
                ``KeepawayRef::resetField`` does; None draws them uniformly (a new game).
        """
        if bodies is not None and len(bodies) != self.n_keepers + self.n_takers:
            raise ValueError(f"bodies must give {self.n_keepers + self.n_takers} directions, got {len(bodies)}")
        hx, hy = self.half_x, self.half_y
        corners = [(-hx, hy, 1.0, -1.0),    # top-left (the ball's corner)
                   (hx, hy, -1.0, -1.0),    # top-right
                   (hx, -hy, -1.0, 1.0)]    # bottom-right
        first = int(rng.integers(self.n_keepers))
        for k in range(self.n_keepers):
            slot = (first + k) % self.n_keepers
            if slot < 3:
                cx, cy, sx, sy = corners[slot]
                x, y = cx + sx * rng.uniform(0.0, 3.0), cy + sy * rng.uniform(0.0, 3.0)
            else:
                x, y = rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)
            sim.place_player(k, x, y, rng.uniform(-math.pi, math.pi) if bodies is None else bodies[k])
        for j in range(self.n_takers):
            x, y = -hx + rng.uniform(0.0, 3.0), -hy + rng.uniform(0.0, 3.0)
            i = self.n_keepers + j
            sim.place_player(i, x, y, rng.uniform(-math.pi, math.pi) if bodies is None else bodies[i])
        sim.place_ball(-hx + 4.0, hy - 4.0)
        self.take_time = 0

    def ball_in_region(self, sim: Simulator) -> bool:
        """Whether the ball's centre is strictly inside the region."""
        return abs(sim.bx) < self.half_x and abs(sim.by) < self.half_y

    def judge(self, sim: Simulator) -> str | None:
        """Check the end rules after a cycle; returns ``"o"``, ``"t"`` or ``None`` (play on)."""
        if not self.ball_in_region(sim):
            return OUT
        if self.take_time >= self.turnover_time:
            return TAKEN
        ka2 = self.kickable_area * self.kickable_area
        bx, by, px, py = sim.bx, sim.by, sim.px, sim.py
        k = self.n_keepers
        for j in range(k, k + self.n_takers):
            if (px[j] - bx) ** 2 + (py[j] - by) ** 2 < ka2:
                self.take_time += 1
                break
        else:
            for i in range(k):
                if (px[i] - bx) ** 2 + (py[i] - by) ** 2 < ka2:
                    self.take_time = 0
                    break
        return None
