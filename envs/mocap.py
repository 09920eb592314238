"""Motion capture as the paper had it: 100 Hz poses, noise, marker loss, a 0.1 s moving average.

The controller and the metrics see only this, never the true state (2.4, 2.5, Fig. S1).
``MotionCapture`` tracks K trials at once (rows), each with its own random stream.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beetle_sim.validation import check_range


@dataclass(frozen=True)
class MocapParams:
    rate_hz: float = 100.0
    """Vicon Bonita cameras at 100 fps (2.4)."""
    position_noise_mm: float = 0.5
    """SD per axis. Vicon errors: ~0.15 mm static, < 2 mm moving (Merriaux et al. 2017)."""
    heading_noise_deg: float = 2.0
    """SD of the heading from three markers ~15 mm apart (assumption: 0.5 mm marker noise)."""
    loss_alpha: float = 0.3
    loss_beta: float = 2.7
    """Each trial's fraction of lost frames ~ Beta(α, β): mean 10 %, and P(> 20 %) ≈ 18 %, the
    share of trials the paper excluded for mis-tracking over 20 % of the time (41/228, 2.5)."""
    loss_burst_s: float = 0.3
    """Mean length of a marker-loss episode; assumption (occlusions come in bursts)."""
    filter_window_s: float = 0.1
    """Moving-average window (2.5); trailing, so a controller can use it online."""
    mislabel_fraction: float = 0.0
    """Share of mis-tracking episodes in which the three markers are tracked but mislabelled, so
    the pose comes with a wrong heading, rather than lost (no pose, the last one held). The paper
    says the markers were "miss-tracked" (2.5) and its program computed the pose from the three
    markers' coordinates (2.4), which covers both. Assumption, bracket 0-1; 0 (all lost) is the
    model before issue 12's capture option. Mislabelled frames count as mis-tracked."""
    mislabel_offset_deg: float = 120.0
    """Heading error of a mislabelled pose: a cyclic relabelling of three markers at the corners
    of a near-equilateral triangle (Fig. S1B) turns the computed heading by about 120°, either way
    at random per episode. Assumption, bracket 90-180."""

    def __post_init__(self) -> None:
        check_range("MocapParams.rate_hz", self.rate_hz, 1.0, 1000.0)
        check_range("MocapParams.position_noise_mm", self.position_noise_mm, 0.0, 50.0)
        check_range("MocapParams.heading_noise_deg", self.heading_noise_deg, 0.0, 90.0)
        check_range("MocapParams.loss_alpha", self.loss_alpha, 1e-3, 1e3)
        check_range("MocapParams.loss_beta", self.loss_beta, 1e-3, 1e3)
        check_range("MocapParams.loss_burst_s", self.loss_burst_s, 1e-3, 100.0)
        check_range("MocapParams.filter_window_s", self.filter_window_s, 0.0, 10.0)
        check_range("MocapParams.mislabel_fraction", self.mislabel_fraction, 0.0, 1.0)
        check_range("MocapParams.mislabel_offset_deg", self.mislabel_offset_deg, 1.0, 180.0)


def load_capture_params(profile: str | None = None, **overrides) -> MocapParams:
    """The capture model: the defaults, the ``profile``'s capture values, then ``overrides``."""
    from dataclasses import replace

    from beetle_sim.profiles import DEFAULT_PROFILE, load_profile, model_field_names

    unknown = set(overrides) - model_field_names()[1]
    if unknown:
        raise ValueError(f"unknown MocapParams fields {sorted(unknown)}")
    return replace(MocapParams(), **{**load_profile(profile or DEFAULT_PROFILE).capture, **overrides})


class MotionCapture:
    """The trackers of K trials: ``start`` a row's trial, then ``observe`` its true poses in order."""

    def __init__(self, params: MocapParams, num: int = 1):
        self.params = params
        self.num = num
        p = params
        self.width = max(1, round(p.filter_window_s * p.rate_hz))
        self._p_recover = 1.0 - math.exp(-(1.0 / p.loss_burst_s) / p.rate_hz)
        self._rngs: list[np.random.Generator | None] = [None] * num
        self.loss_fraction = np.zeros(num)
        self._p_lose = np.zeros(num)
        self._lost = np.zeros(num, dtype=bool)
        self._offset = np.zeros(num)  # heading error of the current mis-tracking episode (0: lost)
        self.frames = np.zeros(num, dtype=int)
        self.lost_frames = np.zeros(num, dtype=int)
        # What the controller sees online, and what the analysis sees: the same filter unless
        # markers can be mislabelled, whose wrong headings the offline analysis drops.
        self._online = TrailingFilter(self.width, num)
        self._offline = TrailingFilter(self.width, num) if params.mislabel_fraction > 0 else self._online
        self.analysed = np.zeros((0, 0, 3))
        """The last ``observe`` call's poses as the analysis sees them (the records' trajectory)."""

    def start(self, k: int, rng: np.random.Generator) -> None:
        """A new trial on row ``k``: its loss rate drawn, nothing tracked yet."""
        p = self.params
        self._rngs[k] = rng
        fraction = float(rng.beta(p.loss_alpha, p.loss_beta))
        self.loss_fraction[k] = fraction
        recover = 1.0 / p.loss_burst_s
        lose = recover * fraction / max(1.0 - fraction, 1e-9)
        self._p_lose[k] = 1.0 - math.exp(-lose / p.rate_hz)
        self._lost[k] = bool(rng.random() < fraction)
        self._offset[k] = self._episode_offsets(rng, 1)[0] if self._lost[k] else 0.0
        self._online.restart(k)
        self._offline.restart(k)
        self.frames[k], self.lost_frames[k] = 0, 0

    def _episode_offsets(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """Heading errors of ``count`` new mis-tracking episodes: 0 (lost) or ±offset (mislabelled).

        Draws nothing while ``mislabel_fraction`` is 0, so the model without it keeps its streams.
        """
        p = self.params
        if p.mislabel_fraction <= 0 or count == 0:
            return np.zeros(count)
        u = rng.random((2, count))
        sign = np.where(u[1] < 0.5, -1.0, 1.0)
        return np.where(u[0] < p.mislabel_fraction, sign * math.radians(p.mislabel_offset_deg), 0.0)

    def _mislabel(self, rows: np.ndarray, before: np.ndarray, lost: np.ndarray) -> np.ndarray:
        """Each mis-tracked frame's heading error (m, n): its episode's, drawn when it begins."""
        m, n = lost.shape
        starts = lost & ~np.concatenate([before[:, None], lost[:, :-1]], axis=1)
        episode = np.cumsum(starts, axis=1)  # 0: the episode running before these frames
        offset = np.zeros((m, n))
        for j, k in enumerate(rows.tolist()):
            table = np.concatenate([[self._offset[k]], self._episode_offsets(self._rngs[k], int(episode[j, -1]))])
            offset[j] = np.where(lost[j], table[episode[j]], 0.0)
            self._offset[k] = table[episode[j, -1]]
        return offset

    def lost_frame_fraction(self, rows=None) -> np.ndarray:
        rows = slice(None) if rows is None else rows
        return self.lost_frames[rows] / np.maximum(self.frames[rows], 1)

    def observe(self, rows, true: np.ndarray, frames: np.ndarray) -> np.ndarray:
        """Track true poses (m, n, 3: x, y mm, heading rad) at the capture rate, ``frames[j]`` of
        them valid for row j; return the filtered poses (m, n, 3) (past a row's frames: padding).

        A frame's filtered pose is the mean of the tracked poses in the trailing window (heading
        as a circular mean); with none in the window the last filtered pose is held. What the
        offline analysis sees of the same frames (mislabelled ones dropped) is left in
        ``analysed``; without mislabels it is the same array.
        """
        rows, frames = np.asarray(rows, dtype=int), np.asarray(frames, dtype=int)
        p = self.params
        m, n, _ = true.shape
        draws, noise = np.zeros((m, n)), np.zeros((m, n, 3))
        for j, (k, count) in enumerate(zip(rows.tolist(), frames.tolist(), strict=True)):
            rng = self._rngs[k]
            rng.random(out=draws[j, :count])
            rng.standard_normal(out=noise[j, :count])
        noise *= [p.position_noise_mm, p.position_noise_mm, math.radians(p.heading_noise_deg)]
        valid = np.arange(n)[None, :] < frames[:, None]
        before = self._lost[rows]
        lost = marker_loss_chain(before, draws < self._p_lose[rows, None], draws >= self._p_recover, valid)
        self._lost[rows] = lost[np.arange(m), frames - 1]
        self.frames[rows] += frames
        self.lost_frames[rows] += lost.sum(axis=1)
        x, y = true[..., 0] + noise[..., 0], true[..., 1] + noise[..., 1]
        heading = true[..., 2] + noise[..., 2]
        if p.mislabel_fraction <= 0:
            out = self.analysed = self._online.apply(rows, true[:, 0], x, y, heading, ~lost & valid, frames)
            return out
        # Mislabelled frames give the controller a pose with a wrong heading; the offline analysis
        # drops them as it drops the lost ones.
        offset = self._mislabel(rows, before, lost)
        mislabelled = offset != 0
        out = self._online.apply(rows, true[:, 0], x, y, heading + offset, ~(lost & ~mislabelled) & valid, frames)
        self.analysed = self._offline.apply(rows, true[:, 0], x, y, heading, ~lost & valid, frames)
        return out


class TrailingFilter:
    """The 0.1 s trailing moving average of K trials' tracked poses (2.5), frame by frame: x, y
    and the heading as a circular mean; a window without a tracked frame holds the last pose."""

    def __init__(self, width: int, num: int):
        self.width = width
        # The last width-1 frames (x, y, sin and cos of the heading; whether each had a pose).
        self._history = np.zeros((num, 4, width - 1))
        self._history_valid = np.zeros((num, width - 1), dtype=bool)
        self.filtered = np.zeros((num, 3))
        self._started = np.zeros(num, dtype=bool)

    def restart(self, k: int) -> None:
        self._history[k], self._history_valid[k] = 0.0, False
        self._started[k] = False

    def apply(self, rows, placement, x, y, heading, tracked_new, frames) -> np.ndarray:
        """Filtered poses (m, n, 3) of rows' new frames (m, n); ``placement`` (m, 3) is the pose
        held before a trial's first tracked frame; ``frames[j]`` of row j's frames are valid."""
        m, n = x.shape
        first = ~self._started[rows]
        if np.any(first):  # before the first tracked frame: the placement pose
            self.filtered[rows[first]] = placement[first]
            self._started[rows] = True
        # The trailing window over the last width-1 frames and these, per component (x, y, sin
        # and cos of the heading, and whether the frame has a pose) along the last axis.
        w = self.width
        tracked = np.concatenate([self._history_valid[rows], tracked_new], axis=1)
        values = np.empty((m, 4, w - 1 + n))
        values[..., : w - 1] = self._history[rows]
        values[:, 0, w - 1 :], values[:, 1, w - 1 :] = x, y
        values[:, 2, w - 1 :], values[:, 3, w - 1 :] = np.sin(heading), np.cos(heading)
        weighted = np.empty((m, 5, w - 1 + n))
        np.multiply(values, tracked[:, None, :], out=weighted[:, :4])
        weighted[:, 4] = tracked
        running = np.zeros((m, 5, w + n))
        np.cumsum(weighted, axis=2, out=running[..., 1:])
        sums = running[..., w:] - running[..., :-w]  # the window ending at each new frame
        count = sums[:, 4]
        have = count > 0
        means = sums[:, :4] / np.where(have, count, 1.0)[:, None, :]
        out = np.stack([means[:, 0], means[:, 1], np.arctan2(means[:, 2], means[:, 3])], axis=-1)
        gaps = np.flatnonzero(~have.all(axis=1))
        if len(gaps):  # hold the last filtered pose through windows without any tracked frame
            hold = np.maximum.accumulate(np.where(have[gaps], np.arange(n)[None, :], -1), axis=1)
            picked = out[gaps[:, None], np.maximum(hold, 0)]
            out[gaps] = np.where((hold >= 0)[..., None], picked, self.filtered[rows[gaps]][:, None, :])
        self.filtered[rows] = out[np.arange(m), frames - 1]
        if w > 1 and np.all(frames == frames[0]):  # the usual case: every row's last frames at once
            self._history[rows] = values[..., frames[0] : frames[0] + w - 1]
            self._history_valid[rows] = tracked[:, frames[0] : frames[0] + w - 1]
        elif w > 1:
            take = frames[:, None] + np.arange(w - 1)[None, :]
            self._history[rows] = np.take_along_axis(values, take[:, None, :], axis=2)
            self._history_valid[rows] = np.take_along_axis(tracked, take, axis=1)
        return out


def marker_loss_chain(start: np.ndarray, lose: np.ndarray, stay: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """The two-state Markov chain of marker loss over frames (m, n), without a loop over them.

    Frame i is lost if the one before was tracked and ``lose[i]``, or was lost and ``stay[i]``;
    ``start`` is each row's state before frame 0, and invalid frames hold the state. A frame
    where ``lose == stay`` sets the state whatever it was; one with ``lose`` and not ``stay``
    flips it; the rest hold it. So a frame's state is the last setting frame's value (or
    ``start``) flipped once per flip since: a cumulative sum, exactly the loop's result.
    """
    lose, stay = lose & valid, stay | ~valid  # invalid frames hold
    m, n = lose.shape
    sets = lose == stay
    flips = np.cumsum(lose & ~stay, axis=1)
    last = np.maximum.accumulate(np.where(sets, np.arange(n)[None, :], -1), axis=1)
    rows = np.arange(m)[:, None]
    at = np.maximum(last, 0)
    base = np.where(last >= 0, lose[rows, at], start[:, None])
    since = flips - np.where(last >= 0, flips[rows, at], 0)
    return (base ^ (since % 2 == 1)) & valid
