"""The path a beetle must follow, in floor coordinates (mm; origin at the sheet's centre).

A ``Path`` is a polyline with the geometry a controller needs: projection of a point onto it
(arc length, signed lateral offset, tangent heading), the point and heading at an arc length,
and its origin and destination. The paper's path is one wavelength of y = 170 sin(2πx/850) mm
(2.4, Fig. 2C; the text drops the "sin"), ~1122 mm long.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from beetle_sim.body import Arena

SINE_AMPLITUDE_MM = 170.0
SINE_WAVELENGTH_MM = 850.0
PROJECTION_ROUNDS = (16, 48)
BRUTE_FORCE_PAIRS = 4096
"""Up to this many point-segment pairs ``Path.project`` measures them all without the tree."""
"""Candidate segments per point in ``Path.project``'s rounds before it measures all of them."""
SINE_STEP_MM = 5.0
"""Spacing of the sine's polyline vertices; the chord error is below 0.04 mm (curvature <= 0.0093/mm)."""


class Path:
    """A polyline from origin to destination."""

    def __init__(self, waypoints_mm, arena: Arena | None = None, name: str = "waypoints"):
        points = np.asarray(waypoints_mm, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
            raise ValueError(f"waypoints_mm must be an N x 2 array with N >= 2, got shape {points.shape}")
        if not np.all(np.isfinite(points)):
            raise ValueError("waypoints_mm must be finite (no NaN or inf)")
        seg = np.diff(points, axis=0)
        seg_len = np.hypot(seg[:, 0], seg[:, 1])
        if np.any(seg_len <= 0):
            raise ValueError("waypoints_mm must not repeat a point (zero-length segment)")
        arena = arena or Arena()
        half_x, half_y = arena.length_mm / 2, arena.width_mm / 2
        outside = (np.abs(points[:, 0]) > half_x) | (np.abs(points[:, 1]) > half_y)
        if np.any(outside):
            k = int(np.argmax(outside))
            raise ValueError(
                f"path leaves the floor: waypoint {k} at ({points[k, 0]:.1f}, {points[k, 1]:.1f}) mm "
                f"is outside x in [-{half_x:g}, {half_x:g}], y in [-{half_y:g}, {half_y:g}]"
            )
        self.name = name
        self.arena = arena
        self.points = points
        self._start = points[:-1]
        self._seg = seg
        self._seg_len = seg_len
        self._cum = np.concatenate([[0.0], np.cumsum(seg_len)])
        self.length_mm = float(self._cum[-1])

    @classmethod
    def sine(
        cls,
        amplitude_mm: float = SINE_AMPLITUDE_MM,
        wavelength_mm: float = SINE_WAVELENGTH_MM,
        arena: Arena | None = None,
    ) -> Path:
        """One wavelength of y = A sin(2πx/λ), centred on the floor (an open point of the paper)."""
        for name, value in (("path_amplitude_mm", amplitude_mm), ("path_wavelength_mm", wavelength_mm)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
        if wavelength_mm <= 0:
            raise ValueError(f"path_wavelength_mm must be > 0, got {wavelength_mm}")
        n = max(2, math.ceil(wavelength_mm / SINE_STEP_MM) + 1)
        x = np.linspace(-wavelength_mm / 2, wavelength_mm / 2, n)
        y = amplitude_mm * np.sin(2 * math.pi * (x + wavelength_mm / 2) / wavelength_mm)
        return cls(
            np.stack([x, y], axis=1),
            arena,
            name=f"sine A={amplitude_mm:g} mm, wavelength={wavelength_mm:g} mm",
        )

    def reversed(self) -> Path:
        """The same path run from its destination to its origin."""
        return Path(self.points[::-1].copy(), self.arena, name=f"{self.name} (reversed)")

    @property
    def origin_mm(self) -> np.ndarray:
        return self.points[0]

    @property
    def destination_mm(self) -> np.ndarray:
        return self.points[-1]

    def project(self, xy_mm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Project points (..., 2) onto the path, exactly.

        Returns arc length (mm) of the nearest point, signed lateral offset (mm; + = left of the
        path's direction) and the path's tangent heading there (rad). Only the segments whose
        midpoints are among a point's nearest (a k-d tree) are measured, in rounds of
        ``PROJECTION_ROUNDS`` candidates; a point whose nearest segment might lie outside them
        (the bound: no segment is nearer than its midpoint's distance less half its length)
        goes to the next round, and after the last is measured against every segment. On ties
        the lower segment wins, so the answer is the brute-force one whatever the pruning.
        """
        p = np.asarray(xy_mm, dtype=float)
        flat = p.reshape(-1, 2)
        n = len(flat)
        everything = np.arange(len(self._seg))
        if n * len(self._seg) <= BRUTE_FORCE_PAIRS:  # a few points: all segments at once, no tree
            best_seg, best_t, best_d2 = self._nearest(flat, np.broadcast_to(everything, (n, len(everything))))
            todo = np.arange(0)
        else:
            best_seg, best_t, best_d2 = np.zeros(n, dtype=int), np.zeros(n), np.zeros(n)
            todo = np.arange(n)
        for candidates in PROJECTION_ROUNDS:
            if len(todo) == 0 or candidates >= len(self._seg):
                break
            reach, near = self._tree.query(flat[todo], k=candidates)
            k, t, d2 = self._nearest(flat[todo], np.sort(near, axis=1))
            certain = reach[:, -1] - self._half_len > np.sqrt(d2)
            done = todo[certain]
            best_seg[done], best_t[done], best_d2[done] = k[certain], t[certain], d2[certain]
            todo = todo[~certain]
        if len(todo):
            best_seg[todo], best_t[todo], best_d2[todo] = self._nearest(
                flat[todo], np.broadcast_to(everything, (len(todo), len(everything)))
            )
        seg = self._seg[best_seg]
        offset = flat - (self._start[best_seg] + best_t[:, None] * seg)
        cross = seg[:, 0] * offset[:, 1] - seg[:, 1] * offset[:, 0]
        lateral = np.sign(cross) * np.sqrt(best_d2)
        arc = self._cum[best_seg] + best_t * self._seg_len[best_seg]
        heading = np.arctan2(seg[:, 1], seg[:, 0])
        shape = p.shape[:-1]
        return arc.reshape(shape), lateral.reshape(shape), heading.reshape(shape)

    def _nearest(self, points: np.ndarray, segs: np.ndarray):
        """The nearest of candidate segments (n, c; ascending) of each point: (segment, t, d²)."""
        start, seg = self._start[segs], self._seg[segs]
        rel_x, rel_y = points[:, None, 0] - start[..., 0], points[:, None, 1] - start[..., 1]
        t = np.clip((rel_x * seg[..., 0] + rel_y * seg[..., 1]) / self._seg_len[segs] ** 2, 0.0, 1.0)
        dx, dy = rel_x - t * seg[..., 0], rel_y - t * seg[..., 1]
        d2 = dx * dx + dy * dy
        best = np.argmin(d2, axis=1)  # the first minimum: the lowest segment on a tie
        rows = np.arange(len(points))
        return segs[rows, best], t[rows, best], d2[rows, best]

    @functools.cached_property
    def _tree(self):
        from scipy.spatial import cKDTree

        return cKDTree(self._start + 0.5 * self._seg)

    @functools.cached_property
    def _half_len(self) -> float:
        return 0.5 * float(self._seg_len.max()) * (1 + 1e-9)

    def point_at(self, arc_mm) -> np.ndarray:
        """Point(s) (..., 2) at arc length(s), clipped to [0, length]."""
        s = np.clip(np.asarray(arc_mm, dtype=float), 0.0, self.length_mm)
        k = np.clip(np.searchsorted(self._cum, s, side="right") - 1, 0, len(self._seg) - 1)
        t = (s - self._cum[k]) / self._seg_len[k]
        return self._start[k] + t[..., None] * self._seg[k]

    def heading_at(self, arc_mm) -> np.ndarray:
        """Tangent heading(s) (rad) at arc length(s)."""
        s = np.clip(np.asarray(arc_mm, dtype=float), 0.0, self.length_mm)
        k = np.clip(np.searchsorted(self._cum, s, side="right") - 1, 0, len(self._seg) - 1)
        return np.arctan2(self._seg[k, 1], self._seg[k, 0])

    def area_between(self, trajectory_mm: np.ndarray) -> float:
        """Area (mm²) between a trajectory and the path: ∫ |lateral offset| d(arc length).

        The integral runs over the trajectory's projection onto the path, so back-and-forth
        travel along the path is not double counted (Whitmire et al. 2013; Fig. 2C).
        """
        arc, lateral, _ = self.project(trajectory_mm)
        return self.area_of(arc, lateral)

    @staticmethod
    def area_of(arc_mm: np.ndarray, lateral_mm: np.ndarray) -> float:
        """``area_between`` from a trajectory's projection (arc length and lateral offset)."""
        arc, lateral = np.asarray(arc_mm), np.asarray(lateral_mm)
        order = np.argsort(arc, kind="stable")
        s, d = arc[order], np.abs(lateral[order])
        return float(np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(s)))
