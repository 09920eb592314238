"""The reduced backend: planar kinematics standing in for the MuJoCo body, for fast RL.

A ``Body`` (``beetle_sim.bodies``) like the physics one: desired motion in, poses out, for K
bodies at once. The desired (speed, yaw rate) goes through the drive map to the CPG's drive,
projected onto the drive map's diamond, and from the drive to the steady speed and yaw rate the
physics body reached at that drive in calibration (linear interpolation of ``beetle-sim
calibrate``'s rollouts, mirrored). That composition is tabulated once over desired motion
(``MOTION_SPEEDS_MM_S`` x ``MOTION_YAWS_DEG_S``, read bilinearly: the one drive -> motion lookup
of the backend); the body follows it with the gait's own amplitude time constant (a growing yaw
rate with a slower onset lag measured against the physics, ``YAW_ONSET_TAU_S``) and the pose
integrates that planar motion. The response model, the session state, the drive map and the
motion-capture model are the physics backend's, so the two share every fitted part. It is an
explicitly named extra backend, validated against the physics (``tests/test_reduced.py``,
``beetle-sim validate-reduced``); physics stays the default.
"""

from __future__ import annotations

import functools
import json
import math

import numpy as np
from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator
from scipy.signal import lfilter

from beetle_sim.anatomy import Anatomy
from beetle_sim.bodies import BodyMotion
from beetle_sim.drive_map import DriveMap, project_to_diamond
from beetle_sim.gait import GaitParams
from beetle_sim.validation import check_count, check_range

REDUCED_DT_S = 0.01
"""The reduced body's step: the capture rate (100 Hz, 2.4), 5x the physics step. The map gives
steady motion, so the step only sets how finely the response kernels (27 ms rise) and the pose
are sampled: Table S1's mean turn comes out 1.4 % larger than at 2 ms (16 beetles). Without
``YAW_ONSET_TAU_S`` the reduced body turned ~6 % more than the physics, the physics' later yaw
onset being absent from a steady-state map; tests/test_reduced.py and ``beetle-sim
validate-reduced`` hold the agreement at this step."""
YAW_ONSET_TAU_S = 0.08
"""Time constant of the lag a growing yaw rate follows on top of the gait's amplitude lag (a
falling one follows the amplitude lag alone). Measured against the physics, not biological: under
a stimulus train the MuJoCo body's yaw rate rises later than the steady-state map followed by the
amplitude lag predicts and falls as fast, so it turns ~6.5 % less per stimulus in the
characterisation at both a 0.6 s and a 1.5 s window, while its free wander (small, slow) is
realised alike (``docs/measured.md``, stop 25). 0 turns the onset lag off. Chosen against the
physics characterisation (30 beetles, s1; 0.07-0.1 s tried): at 0.08 s the physics turns 1.001
times the reduced body at the 0.6 s window and 0.994 times at 1.5 s (0.935 and 0.936 without)."""
MOTION_SPEEDS_MM_S = np.arange(0.0, 200.0 + 1e-9, 1.0)
MOTION_YAWS_DEG_S = np.arange(-400.0, 400.0 + 1e-9, 2.0)
"""The table's grid, 1 mm/s x 2 deg/s; desired motion beyond it is clamped to its edge (the
drive map saturates well inside)."""


def _wrap(angle):
    return (angle + math.pi) % (2 * math.pi) - math.pi


class _MotionLookup:
    """A drive map's calibration grid as an interpolant, and the desired-motion table built on it."""

    def __init__(self, drive_map: DriveMap):
        grid = drive_map.meta.get("grid")
        if not grid:
            raise ValueError("the drive map has no calibration grid (regenerate it: beetle-sim calibrate)")
        drive = np.asarray(grid["drive"], dtype=float)
        motion = np.asarray(grid["motion"], dtype=float)
        drive = np.concatenate([drive, drive * [1.0, -1.0]])  # the body is mirror-symmetric
        motion = np.concatenate([motion, motion * [1.0, -1.0]])
        self._linear = LinearNDInterpolator(drive, motion)
        self._nearest = NearestNDInterpolator(drive, motion)
        speed, yaw = np.meshgrid(MOTION_SPEEDS_MM_S, MOTION_YAWS_DEG_S, indexing="ij")
        forward, turn = drive_map(speed.ravel(), yaw.ravel())
        self.table = self.steady_motion(forward, turn).reshape(*speed.shape, 2)
        self.table.flags.writeable = False
        t = self.table  # each cell's four corners per motion component, (4, 2, cells): flat gathers
        corners = np.stack([t[:-1, :-1], t[:-1, 1:], t[1:, :-1], t[1:, 1:]])  # (4, S-1, W-1, 2)
        self.corners = np.ascontiguousarray(np.moveaxis(corners, -1, 1).reshape(4, 2, -1))
        self.corners.flags.writeable = False

    def steady_motion(self, forward, turn) -> np.ndarray:
        f, t = project_to_diamond(np.asarray(forward, dtype=float), np.asarray(turn, dtype=float))
        points = np.stack([f, t], axis=-1)
        out = self._linear(points)
        missing = np.isnan(out[..., 0])
        if np.any(missing):  # rounding just outside the hull's edge
            out[missing] = self._nearest(points[missing])
        return out


def _motion_lookup(drive_map: DriveMap) -> _MotionLookup:
    """The lookup of a drive map, built once per process (0.3 s; every batch of trials, every
    bank draw and every reduced env builds a body). Keyed by the map's content, so a map edited
    or loaded from another file gets its own."""
    return _lookup_of(json.dumps(drive_map.to_json(), sort_keys=True))


@functools.lru_cache(maxsize=8)
def _lookup_of(drive_map_json: str) -> _MotionLookup:
    return _MotionLookup(DriveMap.from_json(json.loads(drive_map_json)))


class ReducedBody:
    """K planar unicycles driven through the calibrated desired-motion -> motion table."""

    backend = "reduced"

    def __init__(
        self,
        drive_map: DriveMap,
        dt: float = REDUCED_DT_S,
        gait: GaitParams | None = None,
        anatomy: Anatomy | None = None,
        num_bodies: int = 1,
        yaw_onset_tau_s: float = YAW_ONSET_TAU_S,
    ):
        self.num_bodies = check_count("num_bodies", num_bodies, 1, 10_000_000)
        self.drive_map = drive_map
        self._lookup = _motion_lookup(drive_map)
        self.table = self._lookup.table
        self._corners = self._lookup.corners
        self._cells_per_speed = self.table.shape[1] - 1
        self.dt = float(dt)
        self._keep = math.exp(-(gait or GaitParams()).amplitude_rate * self.dt)
        self.yaw_onset_tau_s = check_range("yaw_onset_tau_s", yaw_onset_tau_s, 0.0, 1.0)
        self._onset_keep = math.exp(-self.dt / self.yaw_onset_tau_s) if self.yaw_onset_tau_s > 0 else 0.0
        self._height = (anatomy or Anatomy()).stand_height_mm
        self.pose = np.zeros((self.num_bodies, 3))  # x, y (mm), heading (rad, unwrapped)
        self.motion = np.zeros((self.num_bodies, 2))  # speed mm/s, yaw rate deg/s
        self._lagged = np.zeros((self.num_bodies, 2))  # the gait's amplitude lag, both components
        self._onset = np.zeros(self.num_bodies)  # the slower lag a growing yaw rate follows
        self.unstable_bodies = np.zeros(self.num_bodies, dtype=bool)

    @property
    def unstable(self) -> bool:
        """Body 0 went unstable: never, for planar kinematics."""
        return bool(self.unstable_bodies[0])

    def reset(self, seed: int | None = None, xy_mm=None, heading_rad: float = 0.0, index: int = 0) -> None:
        x, y = (0.0, 0.0) if xy_mm is None else (float(xy_mm[0]), float(xy_mm[1]))
        self.pose[index] = x, y, float(heading_rad)
        self.motion[index] = self._lagged[index] = self._onset[index] = 0.0

    def steady_motion(self, forward, turn) -> np.ndarray:
        """(n, 2) steady speed (mm/s) and yaw rate (deg/s) the physics reached at these drives."""
        return self._lookup.steady_motion(forward, turn)

    def lookup(self, speed_mm_s: np.ndarray, yaw_deg_s: np.ndarray) -> np.ndarray:
        """(2, ...) steady speed (mm/s) and yaw rate (deg/s) for desired speed and yaw arrays,
        each shaped as the inputs, read bilinearly from the table. A desired speed below 0 (a
        backward walk) reads the table at its magnitude and walks backwards: the drive map's
        mirrored drive, which the body realises front-back symmetrically."""
        s_axis, w_axis = MOTION_SPEEDS_MM_S, MOTION_YAWS_DEG_S
        backwards = speed_mm_s < 0
        if np.any(backwards):
            motion = self.lookup(np.abs(speed_mm_s), yaw_deg_s)
            motion[0] = np.where(backwards, -motion[0], motion[0])
            return motion
        s = np.clip(speed_mm_s, s_axis[0], s_axis[-1]) - s_axis[0]
        w = np.clip(yaw_deg_s, w_axis[0], w_axis[-1]) - w_axis[0]
        ds, dw = s_axis[1] - s_axis[0], w_axis[1] - w_axis[0]
        i = np.minimum((s / ds).astype(int), len(s_axis) - 2)
        j = np.minimum((w / dw).astype(int), len(w_axis) - 2)
        a, b = s / ds - i, w / dw - j
        not_b = 1 - b
        c = self._corners[:, :, i * self._cells_per_speed + j]  # (4 corners, 2 components, ...)
        return (1 - a) * (not_b * c[0] + b * c[1]) + a * (not_b * c[2] + b * c[3])

    def start_move(self, rows, speed_mm_s, yaw_deg_s, steps):
        """The motion computed at once (numpy, no threads); the call returned gives it."""
        motion = self._move(rows, speed_mm_s, yaw_deg_s, steps)
        return lambda: motion

    def _move(self, rows, speed_mm_s: np.ndarray, yaw_deg_s: np.ndarray, steps: np.ndarray) -> BodyMotion:
        rows, steps = np.asarray(rows, dtype=int), np.asarray(steps, dtype=int)
        m, n = speed_mm_s.shape
        steady = self.lookup(speed_mm_s, yaw_deg_s)
        keep = self._keep
        # The body follows the drive with the gait's amplitude lag: speed and yaw rate of every
        # row filtered in one call, (2, m, n) along the steps.
        lagged, _ = lfilter([1 - keep], [1, -keep], steady, axis=2, zi=(keep * self._lagged[rows].T)[..., None])
        motion = np.moveaxis(lagged, 0, -1)
        last = np.arange(m), steps - 1
        self._lagged[rows] = motion[last]
        if self._onset_keep > 0:
            # A growing yaw rate is realised later than the amplitude lag alone would (as the
            # physics' yaw under a stimulus train rises, YAW_ONSET_TAU_S); a falling one is not
            # held back.
            c = self._onset_keep
            onset, _ = lfilter([1 - c], [1, -c], steady[1], axis=1, zi=(c * self._onset[rows])[:, None])
            self._onset[rows] = onset[last]
            fast = motion[..., 1]
            slower = (onset * fast > 0) & (np.abs(onset) < np.abs(fast))
            motion[..., 1] = np.where(slower, onset, fast)
        heading = self.pose[rows, 2:3] + np.cumsum(np.radians(motion[..., 1]) * self.dt, axis=1)
        x = self.pose[rows, 0:1] + np.cumsum(motion[..., 0] * np.cos(heading) * self.dt, axis=1)
        y = self.pose[rows, 1:2] + np.cumsum(motion[..., 0] * np.sin(heading) * self.dt, axis=1)
        self.pose[rows] = np.stack([x[last], y[last], heading[last]], axis=1)
        self.motion[rows] = motion[last]
        past = np.arange(n)[None, :] >= steps[:, None]  # padding repeats the last pose
        x, y, heading = (np.where(past, v[last][:, None], v) for v in (x, y, heading))
        forward, turn = self.drive_map(speed_mm_s[last], yaw_deg_s[last])
        return BodyMotion(
            x_mm=x,
            y_mm=y,
            heading_rad=_wrap(heading),
            z_mm=np.full((m, n), self._height),
            drive=np.stack([forward, turn], axis=1),
            unstable=np.zeros(m, dtype=bool),
        )
