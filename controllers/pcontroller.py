"""The paper's feedback controller (2.4, 3.2, Fig. 2A-C): carrot chasing with a proportional
turning law and a thrust command.

Every t_update the controller computes the orientation error θ between the beetle's heading and
its temporal target. If |θ| > 25° (Whitmire et al. 2013) it stimulates the antenna that turns the
beetle towards the target, at f = clip(Kp·|θ| in degrees, 10, 40) Hz, rounded to whole hertz;
otherwise it stimulates the elytra.

Targets (Fig. 2B): the intersection, ahead, of the path with a circle of radius
``lookahead_mm`` centred at the beetle's projection onto the path. A target is kept until the
beetle nearly reaches it (within ``arrive_mm``) or passes it along the path; then a new one is
issued. The paper gives neither radius nor the exact θ -> frequency law (protocol.md, "Open"):
these are documented parameters.
"""

from __future__ import annotations

import math

import numpy as np

from beetle_sim.controllers.base import ELYTRA_ACTION, antenna_action, pose_from_observation
from beetle_sim.envs.path import Path
from beetle_sim.envs.task import LOOKAHEAD_MM
from beetle_sim.validation import check_range

STEER_THRESHOLD_DEG = 25.0
"""|θ| above which the controller steers rather than accelerates (3.2; Whitmire et al. 2013)."""


def carrot(path: Path, xy_mm, radius_mm: float) -> tuple[np.ndarray, float]:
    """The target: where a circle of ``radius_mm`` centred at the projection of ``xy_mm`` onto
    the path meets the path ahead of it (the destination if the circle reaches past it)."""
    arc, _, _ = path.project(np.asarray(xy_mm, dtype=float))
    centre = path.point_at(arc)
    # Arc lengths ahead, finely enough to place the crossing within ~0.5 mm.
    ahead = float(arc) + np.arange(0.0, min(4 * radius_mm, path.length_mm) + 0.5, 0.5)
    points = path.point_at(ahead)
    outside = np.flatnonzero(np.hypot(points[:, 0] - centre[0], points[:, 1] - centre[1]) >= radius_mm)
    if len(outside) == 0 or ahead[outside[0]] >= path.length_mm:
        return path.destination_mm.copy(), path.length_mm
    k = int(outside[0])
    return points[k], float(min(ahead[k], path.length_mm))


class PController:
    """The proportional controller with gain ``kp`` (Hz per degree of orientation error)."""

    action_type = "continuous"

    def __init__(
        self,
        path: Path,
        kp: float = 0.5,
        lookahead_mm: float = LOOKAHEAD_MM,
        arrive_mm: float = 20.0,
        threshold_deg: float = STEER_THRESHOLD_DEG,
        name: str = "pcontroller",
    ):
        for field, value, low, high in (
            ("kp", kp, 0.01, 10.0),
            ("lookahead_mm", lookahead_mm, 1.0, 1000.0),
            ("arrive_mm", arrive_mm, 0.1, 1000.0),
            ("threshold_deg", threshold_deg, 0.0, 180.0),
        ):
            check_range(f"PController.{field}", value, low, high)
        self.path = path
        self.kp = float(kp)
        self.lookahead_mm = float(lookahead_mm)
        self.arrive_mm = float(arrive_mm)
        self.threshold_deg = float(threshold_deg)
        self.name = name
        self.reset()

    def reset(self) -> None:
        self.target_mm: np.ndarray | None = None
        self.target_arc_mm = 0.0
        self.last_theta_deg = 0.0
        self.last_frequency_hz: float | None = None

    def frequency(self, theta_deg: float) -> float:
        """The proportional law: f = clip(Kp |θ|, 10, 40) Hz, in whole hertz."""
        return float(min(max(round(self.kp * abs(theta_deg)), 10), 40))

    def _update_target(self, x: float, y: float) -> None:
        arc, _, _ = self.path.project(np.array([x, y]))
        reached = (
            self.target_mm is not None and math.hypot(self.target_mm[0] - x, self.target_mm[1] - y) < self.arrive_mm
        )
        passed = float(arc) >= self.target_arc_mm
        if self.target_mm is None or reached or passed:
            self.target_mm, self.target_arc_mm = carrot(self.path, (x, y), self.lookahead_mm)

    def act(self, observation: np.ndarray) -> np.ndarray:
        x, y, heading = pose_from_observation(observation)
        self._update_target(x, y)
        bearing = math.atan2(self.target_mm[1] - y, self.target_mm[0] - x)
        theta = math.degrees((bearing - heading + math.pi) % (2 * math.pi) - math.pi)
        self.last_theta_deg = theta
        if abs(theta) > self.threshold_deg:
            self.last_frequency_hz = self.frequency(theta)
            return antenna_action(turn_left=theta > 0, frequency_hz=self.last_frequency_hz)
        self.last_frequency_hz = None
        return ELYTRA_ACTION.copy()
