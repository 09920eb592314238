"""The path a beetle must follow, in floor coordinates (mm; origin at the sheet's centre).

A ``Path`` is a polyline with the geometry a controller needs: projection of a point onto it
(arc length, signed lateral offset, tangent heading), the point and heading at an arc length,
and its origin and destination. The paper's path is one wavelength of y = 170 sin(2πx/850) mm
(2.4, Fig. 2C; the text drops the "sin"), ~1122 mm long.
"""

from __future__ import annotations

import math

import numpy as np

from beetle_sim.body import Arena

SINE_AMPLITUDE_MM = 170.0
SINE_WAVELENGTH_MM = 850.0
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
        """Project points (..., 2) onto the path.

        Returns arc length (mm) of the nearest point, signed lateral offset (mm; + = left of the
        path's direction) and the path's tangent heading there (rad).
        """
        p = np.asarray(xy_mm, dtype=float)
        flat = p.reshape(-1, 2)
        rel = flat[:, None, :] - self._start[None, :, :]
        t = np.clip(np.einsum("nkd,kd->nk", rel, self._seg) / self._seg_len**2, 0.0, 1.0)
        nearest = self._start[None] + t[..., None] * self._seg[None]
        dist2 = np.sum((flat[:, None, :] - nearest) ** 2, axis=-1)
        k = np.argmin(dist2, axis=1)
        rows = np.arange(len(flat))
        seg = self._seg[k]
        offset = flat - nearest[rows, k]
        cross = seg[:, 0] * offset[:, 1] - seg[:, 1] * offset[:, 0]
        lateral = np.sign(cross) * np.sqrt(dist2[rows, k])
        arc = self._cum[k] + t[rows, k] * self._seg_len[k]
        heading = np.arctan2(seg[:, 1], seg[:, 0])
        shape = p.shape[:-1]
        return arc.reshape(shape), lateral.reshape(shape), heading.reshape(shape)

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
        order = np.argsort(arc, kind="stable")
        s, d = arc[order], np.abs(lateral[order])
        return float(np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(s)))


class NearProjector:
    """``Path.project`` for many points at once, through a k-d tree of points along the path:
    only the segments holding the ``candidates`` nearest of them are measured exactly. Equal to
    the brute-force projection wherever the nearest segment holds one of them (points near the
    path, where a beetle is; ``tests/test_batched.py``)."""

    def __init__(self, path: Path, spacing_mm: float = 2.0, candidates: int = 6):
        from scipy.spatial import cKDTree

        self.path = path
        pts, seg_of = [], []
        for k, (start, seg, length) in enumerate(zip(path._start, path._seg, path._seg_len, strict=True)):
            m = max(1, math.ceil(length / spacing_mm))
            pts.append(start + np.linspace(0.0, 1.0, m, endpoint=False)[:, None] * seg)
            seg_of.append(np.full(m, k))
        pts.append(path.points[-1:])
        seg_of.append([len(path._seg) - 1])
        self.tree = cKDTree(np.concatenate(pts))
        self.seg_of = np.concatenate(seg_of)
        self.candidates = candidates

    def project(self, xy_mm):
        p = np.asarray(xy_mm, dtype=float)
        flat = p.reshape(-1, 2)
        _, near = self.tree.query(flat, k=self.candidates)
        segs = self.seg_of[near]  # (n, c) candidate segments
        start, seg, length = self.path._start[segs], self.path._seg[segs], self.path._seg_len[segs]
        rel = flat[:, None, :] - start
        t = np.clip(np.einsum("ncd,ncd->nc", rel, seg) / length**2, 0.0, 1.0)
        offset = rel - t[..., None] * seg
        dist2 = np.einsum("ncd,ncd->nc", offset, offset)
        best = np.argmin(dist2, axis=1)
        rows = np.arange(len(flat))
        k, tk, off, sk = segs[rows, best], t[rows, best], offset[rows, best], seg[rows, best]
        cross = sk[:, 0] * off[:, 1] - sk[:, 1] * off[:, 0]
        lateral = np.sign(cross) * np.sqrt(dist2[rows, best])
        arc = self.path._cum[k] + tk * self.path._seg_len[k]
        heading = np.arctan2(sk[:, 1], sk[:, 0])
        shape = p.shape[:-1]
        return arc.reshape(shape), lateral.reshape(shape), heading.reshape(shape)
