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
"""Candidate segments per point in ``Path.project``'s k-d tree rounds before it measures all of them."""
BRUTE_FORCE_PAIRS = 4096
"""Up to this many point-segment pairs ``Path.project`` measures them all without the tree."""
GRID_CELL_MM = 8.0
"""Side of the cells over the floor whose candidate segments ``Path.project`` keeps."""
GRID_MARGIN_MM = 50.0
"""How far past the floor and the path the cells reach; points beyond go to the k-d tree."""
GRID_MIN_POINTS = 512
"""From this many points at once ``Path.project`` uses the grid (built once per process, ~0.2 s)."""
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
        goes to the next round, and after the last is measured against every segment. In large
        batches, points on the floor (``GRID_MARGIN_MM`` around it) skip the tree: their cell of
        a grid keeps every segment that can be nearest to a point in it (``_CandidateGrid``). On
        ties the lower segment wins, so the answer is the brute-force one whatever the pruning.
        """
        p = np.asarray(xy_mm, dtype=float)
        flat = p.reshape(-1, 2)
        n = len(flat)
        if n * len(self._seg) <= BRUTE_FORCE_PAIRS:  # a few points: all segments at once, no tree
            best_seg, best_t, best_d2 = self._nearest(flat)  # every segment, the same for all
            todo = np.arange(0)
        else:
            best_seg, best_t, best_d2 = np.zeros(n, dtype=int), np.zeros(n), np.zeros(n)
            todo = np.arange(n)
            if n >= GRID_MIN_POINTS:
                todo = self._grid.project(flat, self._nearest, best_seg, best_t, best_d2)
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
            best_seg[todo], best_t[todo], best_d2[todo] = self._nearest(flat[todo])
        seg = self._seg[best_seg]
        offset = flat - (self._start[best_seg] + best_t[:, None] * seg)
        cross = seg[:, 0] * offset[:, 1] - seg[:, 1] * offset[:, 0]
        lateral = np.sign(cross) * np.sqrt(best_d2)
        arc = self._cum[best_seg] + best_t * self._seg_len[best_seg]
        heading = self._seg_heading[best_seg]
        shape = p.shape[:-1]
        return arc.reshape(shape), lateral.reshape(shape), heading.reshape(shape)

    def _nearest(self, points: np.ndarray, segs: np.ndarray | None = None):
        """The nearest of candidate segments (n, c, or 1, c for the same ones for all; ascending;
        None: every segment) of each point: (segment, t, d²)."""
        t, d2 = self._measure(points, segs)
        best = np.argmin(d2, axis=1)  # the first minimum: the lowest segment on a tie
        rows = np.arange(len(points))
        nearest = best if segs is None else np.broadcast_to(segs, d2.shape)[rows, best]
        return nearest, t[rows, best], d2[rows, best]

    @functools.cached_property
    def _seg_heading(self) -> np.ndarray:
        """Each segment's heading (rad)."""
        return np.arctan2(self._seg[:, 1], self._seg[:, 0])

    def _measure(self, points: np.ndarray, segs: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Each point (n) against its candidate segments (n, c, or 1, c for the same ones for
        all; None: every segment, read without a gather): where along each its nearest point
        lies (t in [0, 1]) and the squared distance."""
        x0, y0, sx, sy, len2 = (c if segs is None else c[segs] for c in self._components)
        rel_x, rel_y = points[:, None, 0] - x0, points[:, None, 1] - y0
        t = np.clip((rel_x * sx + rel_y * sy) / len2, 0.0, 1.0)
        dx, dy = rel_x - t * sx, rel_y - t * sy
        return t, dx * dx + dy * dy

    @functools.cached_property
    def _components(self) -> tuple[np.ndarray, ...]:
        """Segment starts (x, y), vectors (x, y) and squared lengths, each contiguous (fast gathers)."""
        columns = (self._start[:, 0], self._start[:, 1], self._seg[:, 0], self._seg[:, 1], self._seg_len**2)
        return tuple(np.ascontiguousarray(c) for c in columns)

    @functools.cached_property
    def _grid(self) -> _CandidateGrid:
        return _candidate_grid(self.points.tobytes(), len(self.points), self.arena)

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


class _CandidateGrid:
    """Square cells over the floor, each with the segments that can be nearest to a point in it.

    For a cell with centre c and half-diagonal h, and a point p in it, |d(p, s) - d(c, s)| <= h
    for every segment s; so p's nearest segment (and every tie) is among those with
    d(c, s) <= min over s' of d(c, s') + 2h. A cell's list is ascending and padded with its last
    entry, so ``Path._nearest`` over its first ``count`` or more entries picks what it would
    over all segments.
    """

    def __init__(self, path: Path, low: np.ndarray, shape: tuple[int, int]):
        self.low, self.shape = low, shape
        nx, ny = shape
        ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        centres = low + GRID_CELL_MM * (np.stack([ix.ravel(), iy.ravel()], axis=1) + 0.5)
        band = 2 * (GRID_CELL_MM / math.sqrt(2)) * (1 + 1e-9) + 1e-6
        d = np.sqrt(path._measure(centres)[1])  # every segment
        keep = d <= d.min(axis=1, keepdims=True) + band
        self.count = keep.sum(axis=1)
        order = np.argsort(~keep, axis=1, kind="stable")[:, : self.count.max()]  # kept ones first, ascending
        last = order[np.arange(len(order)), self.count - 1]
        self.candidates = np.where(np.arange(order.shape[1]) < self.count[:, None], order, last[:, None])

    def project(self, points: np.ndarray, nearest, best_seg, best_t, best_d2) -> np.ndarray:
        """Fill the nearest segment, t and d² of the points inside the grid (``nearest``: the
        path's measure over candidates); return the indices of the points outside it."""
        cell = np.floor((points - self.low) / GRID_CELL_MM).astype(np.int64)
        nx, ny = self.shape
        inside = (cell[:, 0] >= 0) & (cell[:, 0] < nx) & (cell[:, 1] >= 0) & (cell[:, 1] < ny)
        where = np.flatnonzero(inside)
        flat = cell[where, 0] * ny + cell[where, 1]
        count = self.count[flat]
        width = 1 << np.ceil(np.log2(np.maximum(count, 1))).astype(int)  # buckets of padded widths
        for w in np.unique(width):
            pick = width == w
            rows = where[pick]
            k, t, d2 = nearest(points[rows], self.candidates[flat[pick], : min(int(w), self.candidates.shape[1])])
            best_seg[rows], best_t[rows], best_d2[rows] = k, t, d2
        return np.flatnonzero(~inside)


@functools.lru_cache(maxsize=16)
def _candidate_grid(points: bytes, n: int, arena: Arena) -> _CandidateGrid:
    """The grid of a path (its vertices as bytes) on a floor, built once per process."""
    path = Path(np.frombuffer(points).reshape(n, 2), arena)
    half = np.array([arena.length_mm, arena.width_mm]) / 2
    low = np.minimum(-half, path.points.min(axis=0)) - GRID_MARGIN_MM
    high = np.maximum(half, path.points.max(axis=0)) + GRID_MARGIN_MM
    shape = tuple(int(v) for v in np.ceil((high - low) / GRID_CELL_MM))
    return _CandidateGrid(path, low, shape)
