"""Motion capture as the paper had it: 100 Hz poses, noise, marker loss, a 0.1 s moving average.

The controller and the metrics see only this, never the true state (2.4, 2.5, Fig. S1).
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

    def __post_init__(self) -> None:
        check_range("MocapParams.rate_hz", self.rate_hz, 1.0, 1000.0)
        check_range("MocapParams.position_noise_mm", self.position_noise_mm, 0.0, 50.0)
        check_range("MocapParams.heading_noise_deg", self.heading_noise_deg, 0.0, 90.0)
        check_range("MocapParams.loss_alpha", self.loss_alpha, 1e-3, 1e3)
        check_range("MocapParams.loss_beta", self.loss_beta, 1e-3, 1e3)
        check_range("MocapParams.loss_burst_s", self.loss_burst_s, 1e-3, 100.0)
        check_range("MocapParams.filter_window_s", self.filter_window_s, 0.0, 10.0)


class MotionCapture:
    """One trial's tracker: call ``observe`` with each stretch of true poses, in order."""

    def __init__(self, params: MocapParams, rng: np.random.Generator):
        self.params = params
        self.rng = rng
        p = params
        self.loss_fraction = float(rng.beta(p.loss_alpha, p.loss_beta))
        dt = 1.0 / p.rate_hz
        recover = 1.0 / p.loss_burst_s
        lose = recover * self.loss_fraction / max(1.0 - self.loss_fraction, 1e-9)
        self._p_lose = 1.0 - math.exp(-lose * dt)
        self._p_recover = 1.0 - math.exp(-recover * dt)
        self._lost = bool(rng.random() < self.loss_fraction)
        self._width = max(1, round(p.filter_window_s * p.rate_hz))
        # The last width-1 frames (values and whether they had a pose), for the trailing window.
        self._history = np.zeros((self._width - 1, 4))
        self._history_valid = np.zeros(self._width - 1, dtype=bool)
        self.frames = 0
        self.lost_frames = 0
        self.filtered: np.ndarray | None = None

    @property
    def lost_frame_fraction(self) -> float:
        return self.lost_frames / self.frames if self.frames else 0.0

    def observe(self, x_mm: np.ndarray, y_mm: np.ndarray, heading_rad: np.ndarray) -> np.ndarray:
        """Track the true poses (sampled at the capture rate); return filtered poses (n, 3).

        A frame's filtered pose is the mean of the tracked poses in the trailing window (heading
        as a circular mean); with none in the window the last filtered pose is held.
        """
        n = len(x_mm)
        p = self.params
        draws = self.rng.random(n)
        sd = [p.position_noise_mm, p.position_noise_mm, math.radians(p.heading_noise_deg)]
        noise = self.rng.standard_normal((n, 3)) * sd
        lost = np.empty(n, dtype=bool)
        state = self._lost
        for k in range(n):  # two-state Markov chain of marker loss
            state = bool(draws[k] >= self._p_recover) if state else bool(draws[k] < self._p_lose)
            lost[k] = state
        self._lost = state
        self.frames += n
        self.lost_frames += int(lost.sum())

        heading = heading_rad + noise[:, 2]
        values = np.stack([x_mm + noise[:, 0], y_mm + noise[:, 1], np.sin(heading), np.cos(heading)], axis=1)
        all_values = np.concatenate([self._history, values])
        all_valid = np.concatenate([self._history_valid, ~lost])
        weighted = np.concatenate([np.zeros((1, 5)), np.cumsum(np.c_[all_values * all_valid[:, None], all_valid], 0)])
        w = self._width
        sums = weighted[w:] - weighted[:-w]  # window ending at each new frame
        count = sums[:, 4]
        have = count > 0
        means = sums[:, :4] / np.where(have, count, 1.0)[:, None]
        filtered = np.stack([means[:, 0], means[:, 1], np.arctan2(means[:, 2], means[:, 3])], axis=1)
        if self.filtered is None:  # before the first tracked frame: the placement pose
            self.filtered = np.array([x_mm[0], y_mm[0], heading_rad[0]])
        # Hold the last filtered pose through windows without any tracked frame.
        idx = np.where(have, np.arange(n), -1)
        idx = np.maximum.accumulate(idx)
        out = np.where((idx >= 0)[:, None], filtered[np.maximum(idx, 0)], self.filtered)
        self.filtered = out[-1].copy()
        keep = w - 1
        if keep:
            self._history = all_values[-keep:]
            self._history_valid = all_valid[-keep:]
        return out
