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

from beetle_sim.controllers.base import ELYTRA_ACTION, antenna_action, poses_from_observations
from beetle_sim.envs.path import Path
from beetle_sim.envs.task import LOOKAHEAD_MM
from beetle_sim.validation import check_range

STEER_THRESHOLD_DEG = 25.0
"""|θ| above which the controller steers rather than accelerates (3.2; Whitmire et al. 2013)."""


def carrot(path: Path, xy_mm, radius_mm: float) -> tuple[np.ndarray, float]:
    """The target: where a circle of ``radius_mm`` centred at the projection of ``xy_mm`` onto
    the path meets the path ahead of it (the destination if the circle reaches past it)."""
    arc, _, _ = path.project(np.asarray(xy_mm, dtype=float).reshape(1, 2))
    targets, target_arcs = carrots(path, arc, radius_mm)
    return targets[0], float(target_arcs[0])


def carrots(path: Path, arc_mm: np.ndarray, radius_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """``carrot`` of the points whose projections onto ``path`` lie at arc lengths ``arc_mm``
    (n): targets (n, 2) and their arc lengths (n), each row's numbers those of its own call."""
    arc = np.asarray(arc_mm, dtype=float)
    centre = path.point_at(arc)
    # Arc lengths ahead, finely enough to place the crossing within ~0.5 mm.
    ahead = arc[:, None] + np.arange(0.0, min(4 * radius_mm, path.length_mm) + 0.5, 0.5)[None, :]
    points = path.point_at(ahead)
    outside = np.hypot(points[..., 0] - centre[:, None, 0], points[..., 1] - centre[:, None, 1]) >= radius_mm
    first = outside.argmax(axis=1)
    rows = np.arange(len(arc))
    crossing = ahead[rows, first]
    beyond = ~outside[rows, first] | (crossing >= path.length_mm)  # the circle reaches past the end
    targets = np.where(beyond[:, None], path.destination_mm, points[rows, first])
    return targets, np.where(beyond, path.length_mm, np.minimum(crossing, path.length_mm))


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

    def act(self, observation: np.ndarray) -> np.ndarray:
        [action] = act_many([self], np.asarray(observation)[None, :])
        return action

    def _needs_target(self, x: float, y: float, arc: float) -> bool:
        """No target yet, or the current one nearly reached or passed along the path."""
        if self.target_mm is None:
            return True
        reached = math.hypot(self.target_mm[0] - x, self.target_mm[1] - y) < self.arrive_mm
        return reached or arc >= self.target_arc_mm

    def _decide(self, x: float, y: float, heading: float) -> np.ndarray:
        """The command towards the current target from the pose (x, y mm; heading rad)."""
        bearing = math.atan2(self.target_mm[1] - y, self.target_mm[0] - x)
        theta = math.degrees((bearing - heading + math.pi) % (2 * math.pi) - math.pi)
        self.last_theta_deg = theta
        if abs(theta) > self.threshold_deg:
            self.last_frequency_hz = self.frequency(theta)
            return antenna_action(turn_left=theta > 0, frequency_hz=self.last_frequency_hz)
        self.last_frequency_hz = None
        return ELYTRA_ACTION.copy()


def act_many(controllers: list, observations: np.ndarray) -> list:
    """Each controller's action on its own observation (row j of ``observations`` is
    ``controllers[j]``'s): what ``[c.act(o) for c, o in ...]`` gives, with the P-controllers'
    projections onto their paths and their new targets computed in one call per path (and
    look-ahead), not one per controller. Other controllers act one by one."""
    actions = [None if isinstance(c, PController) else c.act(o) for c, o in zip(controllers, observations, strict=True)]
    rows = [j for j, c in enumerate(controllers) if isinstance(c, PController)]
    if not rows:
        return actions
    ps = [controllers[j] for j in rows]
    x, y, heading = poses_from_observations(np.asarray(observations)[rows])
    arc = np.empty(len(ps))
    for group in _grouped(ps, lambda c: id(c.path)):
        arc[group] = ps[group[0]].path.project(np.stack([x[group], y[group]], axis=1))[0]
    xs, ys, arcs = x.tolist(), y.tolist(), arc.tolist()
    renew = np.array([i for i, c in enumerate(ps) if c._needs_target(xs[i], ys[i], arcs[i])], dtype=int)
    for group in _grouped([ps[i] for i in renew], lambda c: (id(c.path), c.lookahead_mm)):
        c = ps[renew[group[0]]]
        targets, target_arcs = carrots(c.path, arc[renew[group]], c.lookahead_mm)
        for i, target, target_arc in zip(renew[group], targets, target_arcs.tolist(), strict=True):
            ps[i].target_mm, ps[i].target_arc_mm = target, target_arc
    for j, c, xi, yi, hi in zip(rows, ps, xs, ys, heading.tolist(), strict=True):
        actions[j] = c._decide(xi, yi, hi)
    return actions


def _grouped(items: list, key) -> list[np.ndarray]:
    """Positions in ``items`` grouped by ``key(item)``, groups in order of first appearance."""
    groups: dict = {}
    for i, item in enumerate(items):
        groups.setdefault(key(item), []).append(i)
    return [np.array(group, dtype=int) for group in groups.values()]
