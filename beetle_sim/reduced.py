"""The reduced backend: planar kinematics standing in for the MuJoCo body, for fast RL.

Same interface as ``Walker`` where ``Beetle`` and the env use it (``reset``, ``advance``, ``dt``,
``unstable``). A drive (forward, turn) is projected onto the drive map's diamond, turned into
the steady speed and yaw rate the physics body reached at that drive in calibration (linear
interpolation of ``beetle-sim calibrate``'s rollouts, mirrored), and followed with the gait's
own amplitude time constant; the pose integrates that planar motion. The response model, the
session state, the drive map and the motion-capture model are the physics backend's, so the two
share every fitted part. It is an explicitly named extra backend, validated against the physics
(``tests/test_reduced.py``); physics stays the default.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator
from scipy.signal import lfilter

from beetle_sim.anatomy import Anatomy
from beetle_sim.drive_map import DriveMap, project_to_diamond
from beetle_sim.gait import GaitParams
from beetle_sim.walker import Pose

REDUCED_DT_S = 0.01
"""The reduced body's step: the capture rate (100 Hz, 2.4), 5x the physics step. The map gives
steady motion, so the step only sets how finely the response kernels (27 ms rise) and the pose
are sampled: Table S1's mean turn comes out 1.4 % larger than at 2 ms (16 beetles). The reduced
body turns ~6 % more than the physics in all (~4.5 % without that), the physics' transient yaw
lag being absent from a steady-state map; tests/test_reduced.py and ``beetle-sim
validate-reduced`` hold the agreement at this step."""


class ReducedBody:
    """Planar unicycle kinematics driven by the calibrated drive -> motion map."""

    backend = "reduced"

    def __init__(
        self,
        drive_map: DriveMap,
        dt: float = REDUCED_DT_S,
        gait: GaitParams | None = None,
        anatomy: Anatomy | None = None,
    ):
        grid = drive_map.meta.get("grid")
        if not grid:
            raise ValueError("the drive map has no calibration grid (regenerate it: beetle-sim calibrate)")
        drive = np.asarray(grid["drive"], dtype=float)
        motion = np.asarray(grid["motion"], dtype=float)
        drive = np.concatenate([drive, drive * [1.0, -1.0]])  # the body is mirror-symmetric
        motion = np.concatenate([motion, motion * [1.0, -1.0]])
        self._linear = LinearNDInterpolator(drive, motion)
        self._nearest = NearestNDInterpolator(drive, motion)
        self.dt = float(dt)
        self._keep = math.exp(-(gait or GaitParams()).amplitude_rate * self.dt)
        self._height = (anatomy or Anatomy()).stand_height_mm
        self.on_states = None
        self.reset()

    def reset(self, seed: int | None = None, xy_mm=None, heading_rad: float = 0.0) -> None:
        x, y = (0.0, 0.0) if xy_mm is None else (float(xy_mm[0]), float(xy_mm[1]))
        self._state = np.array([x, y, float(heading_rad)])
        self._motion = np.zeros(2)  # speed mm/s, yaw rate deg/s
        self._time = 0.0
        self.unstable = False

    def steady_motion(self, forward, turn) -> np.ndarray:
        """(n, 2) steady speed (mm/s) and yaw rate (deg/s) the physics reached at these drives."""
        f, t = project_to_diamond(np.asarray(forward, dtype=float), np.asarray(turn, dtype=float))
        points = np.stack([f, t], axis=-1)
        out = self._linear(points)
        missing = np.isnan(out[..., 0])
        if np.any(missing):  # rounding just outside the hull's edge
            out[missing] = self._nearest(points[missing])
        return out

    def advance(self, forward, turn) -> Pose:
        forward = np.asarray(forward, dtype=float)
        turn = np.broadcast_to(np.asarray(turn, dtype=float), forward.shape)
        steady = self.steady_motion(forward, turn)
        motion = np.empty_like(steady)
        for k in range(2):  # the body follows the drive with the gait's amplitude lag
            motion[:, k], _ = lfilter(
                [1 - self._keep], [1, -self._keep], steady[:, k], zi=[self._keep * self._motion[k]]
            )
        x0, y0, h0 = self._state
        heading = h0 + np.cumsum(np.radians(motion[:, 1]) * self.dt)
        x = x0 + np.cumsum(motion[:, 0] * np.cos(heading) * self.dt)
        y = y0 + np.cumsum(motion[:, 0] * np.sin(heading) * self.dt)
        n = len(forward)
        times = self._time + self.dt * np.arange(1, n + 1)
        self._state = np.array([x[-1], y[-1], heading[-1]])
        self._motion = motion[-1].copy()
        self._time = float(times[-1])
        wrapped = (heading + math.pi) % (2 * math.pi) - math.pi
        return Pose(times, x, y, np.full(n, self._height), wrapped)
