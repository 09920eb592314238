"""The paper's turning and thrust characterisation (Table S1, Fig. 1D-F), as a protocol.

The paper reconstructed its turning responses from the Kp = 0.5 navigation runs: stimuli every
1-2 s on freely walking beetles, frequencies spread over 10-40 Hz, grouped into four bins, outliers
beyond ±2.7 SD removed (2.5). This protocol reproduces that setting without the path task:
each virtual beetle walks freely and receives antenna stimuli on both sides (random side, at
most a few in a row on one antenna, as a controller alternating its corrections would) at random
integer frequencies in 10-40 Hz, with elytra stimuli interleaved, one stimulus per interval.

Measurement, from the thorax trajectory:
- turning angle: heading change from a stimulus' onset to ``turn_window_s`` later; the window
  is the 400 ms train of Fig. 1D plus 200 ms for the response to fade;
- elytra speed gain: mean 100 ms-window speed over ``speed_window_s`` after onset minus that over
  ``speed_window_s`` before it (Fig. 1F: "stimulation-free" vs "stimulation" periods).

Each is taken twice: from the body's true poses (what ``beetle_sim.fit`` targets), and as the
paper took it, from the motion capture's filtered trajectory (100 Hz, noise, marker loss, the
0.1 s trailing average; 2.4-2.5), with the same functions the navigations' records use
(``capture_turning_angles``, ``capture_speed_gains``). The capture's lag takes part of a fast
response out of the windows (docs/measured.md, stop 39).

``beetle_sim.fit`` emulates exactly this protocol at the response-model level;
``beetle-sim characterize`` runs it on the physics.
"""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from beetle_sim.envs.mocap import MocapParams, MotionCapture
from beetle_sim.stimuli import AntennaStimulus, ElytraStimulus, Side, Stimulus
from beetle_sim.validation import check_range

FREQUENCY_BINS_HZ = ((10, 16), (17, 24), (25, 32), (33, 40))
"""Table S1's groups (2.5); stimulus frequencies are whole hertz."""


@dataclass(frozen=True)
class CharacterizationProtocol:
    beetles: int = 100
    """Table S1 pooled N = 16 beetles, whose gains differ by a CV of ~0.35, so 16 beetles put
    ~9 % sampling error on every mean; 100 estimate the population's table to ~4 %.
    ``beetles=16`` reproduces the paper's sample size, and its spread."""
    antenna_stimuli: int = 54
    """Per beetle: Table S1's n = 859 stimuli over 16 beetles."""
    elytra_stimuli: int = 10
    """Per beetle; assumption (Fig. 1F gives no count)."""
    interval_s: float = 2.0
    """Between stimulus onsets; the paper's t_update ranged 1.0-2.0 s."""
    settle_s: float = 2.0
    """Free walking before the first stimulus."""
    max_run: int = 3
    """Most consecutive stimuli on one antenna; assumption (a correcting controller alternates)."""
    turn_window_s: float = 0.6
    speed_window_s: float = 0.5
    outlier_sd: float = 2.7
    """Outliers beyond ±2.7 SD of their bin are removed (2.5)."""
    capture: MocapParams = field(default_factory=MocapParams)
    """The motion capture the captured measures are taken through (the profile's, from the
    command line)."""

    LIMITS: ClassVar[dict[str, tuple[int, int]]] = {
        "beetles": (1, 10_000),
        "antenna_stimuli": (1, 100_000),
        "elytra_stimuli": (0, 100_000),
        "max_run": (1, 1000),
    }
    """The integer fields' ranges (the command line checks its flags against them)."""

    def __post_init__(self) -> None:
        if not isinstance(self.capture, MocapParams):
            raise TypeError(f"CharacterizationProtocol.capture must be a MocapParams, got {self.capture!r}")
        for name, (low, high) in self.LIMITS.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise ValueError(
                    f"CharacterizationProtocol.{name} must be an integer in [{low}, {high}], got {value!r}"
                )
        for name, low, high in (
            ("interval_s", 1.0, 60.0),
            ("settle_s", 0.5, 600.0),
            ("turn_window_s", 0.05, 5.0),
            ("speed_window_s", 0.05, 5.0),
            ("outlier_sd", 0.5, 10.0),
        ):
            check_range(f"CharacterizationProtocol.{name}", getattr(self, name), low, high)
        if self.turn_window_s >= self.interval_s or self.speed_window_s >= self.interval_s / 2:
            raise ValueError(
                f"CharacterizationProtocol windows ({self.turn_window_s}, {self.speed_window_s} s) must fit "
                f"inside the interval ({self.interval_s} s)"
            )

    def schedule(self, rng: np.random.Generator) -> list[Stimulus]:
        """One beetle's stimuli in order, one per interval."""
        kinds = np.array(["antenna"] * self.antenna_stimuli + ["elytra"] * self.elytra_stimuli)
        rng.shuffle(kinds)
        stimuli: list[Stimulus] = []
        run_side, run = None, 0
        for kind in kinds:
            if kind == "elytra":
                stimuli.append(ElytraStimulus())
                continue
            side = Side.LEFT if rng.random() < 0.5 else Side.RIGHT
            if side == run_side and run >= self.max_run:
                side = Side.RIGHT if side is Side.LEFT else Side.LEFT
            run = run + 1 if side == run_side else 1
            run_side = side
            stimuli.append(AntennaStimulus(side, float(rng.integers(10, 41))))
        return stimuli

    def duration_s(self) -> float:
        return self.settle_s + self.interval_s * (self.antenna_stimuli + self.elytra_stimuli)


def frequency_bin(frequency_hz: float) -> int:
    """Index of the Table S1 bin holding a whole-hertz frequency."""
    f = round(frequency_hz)
    for k, (low, high) in enumerate(FREQUENCY_BINS_HZ):
        if low <= f <= high:
            return k
    raise ValueError(f"frequency_hz must be in [10, 40], got {frequency_hz!r}")


def capture_turning_angles(time_s: np.ndarray, heading_rad: np.ndarray, onsets_s, window_s: float) -> list[float]:
    """Heading change (deg) over ``window_s`` from each onset on a captured trajectory (times,
    unwrapped headings): from the last frame before the onset to the first at or after the
    window's end. Onsets whose window runs past the trajectory are left out, so the angles are
    those of the first onsets."""
    angles = []
    for onset in onsets_s:
        i0 = int(np.searchsorted(time_s, onset))
        i1 = int(np.searchsorted(time_s, onset + window_s))
        if i1 < len(time_s):
            angles.append(math.degrees(heading_rad[i1] - heading_rad[max(i0 - 1, 0)]))
    return angles


def _gain_frames(time_s: np.ndarray, onsets_s, window_s: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Each onset's frame, whether both of its ``window_s`` windows lie inside the trajectory,
    and the windows' length in frames."""
    dt = float(np.median(np.diff(time_s))) if len(time_s) > 1 else 0.01
    span = round(window_s / dt)
    frames = np.searchsorted(time_s, list(onsets_s))
    return frames, (frames >= span) & (frames + span <= len(time_s)), span


def speed_gain_onsets(time_s: np.ndarray, onsets_s, window_s: float) -> np.ndarray:
    """Which onsets ``capture_speed_gains`` measures (a boolean per onset): those with both of
    their ``window_s`` windows inside the trajectory."""
    return _gain_frames(time_s, onsets_s, window_s)[1]


def capture_window_speeds(time_s: np.ndarray, xy_mm: np.ndarray, onsets_s, window_s: float) -> list[tuple]:
    """Per onset with both windows inside a captured trajectory (``speed_gain_onsets``): the mean
    100 ms-window speed (mm/s) over ``window_s`` before it and after it, and the fastest window
    after it."""
    from beetle_sim.walker import window_speed

    frames, kept, span = _gain_frames(time_s, onsets_s, window_s)
    if not kept.any():
        return []
    fine = window_speed(time_s, xy_mm[:, 0], xy_mm[:, 1])
    return [
        (float(fine[i0 - span : i0].mean()), float(fine[i0 : i0 + span].mean()), float(fine[i0 : i0 + span].max()))
        for i0 in frames[kept]
    ]


def capture_speed_gains(time_s: np.ndarray, xy_mm: np.ndarray, onsets_s, window_s: float) -> list[float]:
    """Each onset's speed gain (mm/s) on a captured trajectory: the mean 100 ms-window speed over
    ``window_s`` after it minus that over ``window_s`` before it (Fig. 1F). Onsets without both
    windows inside the trajectory are left out (``speed_gain_onsets`` says which)."""
    return [after - before for before, after, _ in capture_window_speeds(time_s, xy_mm, onsets_s, window_s)]


def captured_trajectory(
    capture: MocapParams, rng: np.random.Generator, t: np.ndarray, x: np.ndarray, y: np.ndarray, heading: np.ndarray
) -> np.ndarray:
    """(n, 4) time, x, y, unwrapped heading of a true trajectory (poses at the body's steps
    ``t``) as the offline analysis sees it through ``capture``: every frame's pose at the
    capture rate, tracked, filtered."""
    dt = float(t[1] - t[0])
    every = max(1, round(1.0 / (capture.rate_hz * dt)))
    frames = np.arange(every - 1, len(t), every)
    tracker = MotionCapture(capture, 1)
    tracker.start(0, rng)
    tracker.observe([0], np.stack([x[frames], y[frames], heading[frames]], axis=-1)[None], np.array([len(frames)]))
    seen = tracker.analysed[0]
    return np.column_stack((t[frames], seen[:, :2], np.unwrap(seen[:, 2])))


def trimmed_stats(values: np.ndarray, outlier_sd: float) -> tuple[float, float, int]:
    """Mean, SD (ddof 1) and count after one pass of removing values beyond ±k SD (2.5)."""
    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return (float(values.mean()) if len(values) else math.nan), math.nan, len(values)
    mean, sd = values.mean(), values.std(ddof=1)
    kept = values[np.abs(values - mean) <= outlier_sd * sd]
    return float(kept.mean()), float(kept.std(ddof=1)), len(kept)


def table_s1_rows(sides, frequencies, angles, outlier_sd: float) -> list[dict]:
    """Table S1 as rows: per stimulated antenna and frequency bin, trimmed mean and SD."""
    sides, frequencies, angles = np.asarray(sides), np.asarray(frequencies, float), np.asarray(angles, float)
    bins = np.array([frequency_bin(f) for f in frequencies]) if len(frequencies) else np.array([], int)
    rows = []
    for side in ("left", "right"):
        for k, (low, high) in enumerate(FREQUENCY_BINS_HZ):
            mean, sd, n = trimmed_stats(angles[(sides == side) & (bins == k)], outlier_sd)
            rows.append(
                {
                    "side": side,
                    "freq_low_hz": low,
                    "freq_high_hz": high,
                    "mean_deg": mean,
                    "sd_deg": sd,
                    "n": n,
                }
            )
    return rows


TRACE_BEFORE_S, TRACE_AFTER_S, TRACE_HZ = 0.5, 1.0, 100.0
"""Traces around each onset for Fig. 1D/1F-style plots, sampled at the capture rate (2.4)."""


@dataclass
class CharacterizationResult:
    """Per-stimulus measurements of a physics characterisation run."""

    beetle: list[int] = field(default_factory=list)
    side: list[str] = field(default_factory=list)
    frequency_hz: list[float] = field(default_factory=list)
    angle_deg: list[float] = field(default_factory=list)
    """Measured from the physics trajectory."""
    commanded_angle_deg: list[float] = field(default_factory=list)
    """The same window's integral of the response model's desired yaw rate."""
    elytra_gain_mm_s: list[float] = field(default_factory=list)
    commanded_elytra_gain_mm_s: list[float] = field(default_factory=list)
    """The same windows' gain in the response model's desired speed."""
    yaw_traces: list[np.ndarray] = field(default_factory=list)
    """Heading rate (deg/s) from TRACE_BEFORE_S before to TRACE_AFTER_S after each antenna onset."""
    speed_traces: list[np.ndarray] = field(default_factory=list)
    """Speed (mm/s) around each elytra onset."""
    captured_angle_deg: list[float] = field(default_factory=list)
    """``angle_deg`` measured as the paper did, through the motion capture."""
    captured_elytra_gain_mm_s: list[float] = field(default_factory=list)
    """``elytra_gain_mm_s`` through the motion capture."""
    simulated_s: float = 0.0
    unstable: bool = False

    def extend(self, other: CharacterizationResult) -> None:
        for name in (
            "beetle",
            "side",
            "frequency_hz",
            "angle_deg",
            "commanded_angle_deg",
            "elytra_gain_mm_s",
            "commanded_elytra_gain_mm_s",
            "yaw_traces",
            "speed_traces",
            "captured_angle_deg",
            "captured_elytra_gain_mm_s",
        ):
            getattr(self, name).extend(getattr(other, name))
        self.simulated_s += other.simulated_s
        self.unstable |= other.unstable

    def table_s1(self, outlier_sd: float, captured: bool = False) -> list[dict]:
        """Table S1 of the true-pose angles, or of those measured through the capture."""
        angles = self.captured_angle_deg if captured else self.angle_deg
        return table_s1_rows(self.side, self.frequency_hz, angles, outlier_sd)


def characterize_beetle(
    protocol: CharacterizationProtocol, beetle, beetle_id: int, population_seed: int = 0, seed: int = 0
) -> CharacterizationResult:
    """Run ``protocol`` on beetle ``beetle_id`` of ``population_seed`` (a fresh session)."""
    from beetle_sim.walker import window_speed

    out = CharacterizationResult()
    before, after = round(TRACE_BEFORE_S * TRACE_HZ), round(TRACE_AFTER_S * TRACE_HZ)
    beetle.population_seed = population_seed
    beetle.select(beetle_id)
    beetle.start_trial(seed=int(np.random.SeedSequence([seed, beetle_id]).generate_state(1)[0]))
    schedule = protocol.schedule(np.random.default_rng([seed, beetle_id, 1]))
    parts, onsets = [beetle.advance(protocol.settle_s)], []
    for stimulus in schedule:
        onsets.append(beetle.time_s)
        beetle.stimulate(stimulus)
        parts.append(beetle.advance(protocol.interval_s))
    t = np.concatenate([m.pose.time_s for m in parts])
    heading = np.unwrap(np.concatenate([m.pose.heading_rad for m in parts]))
    x = np.concatenate([m.pose.x_mm for m in parts])
    y = np.concatenate([m.pose.y_mm for m in parts])
    desired_yaw = np.concatenate([m.desired_yaw_deg_s for m in parts])
    desired_speed = np.concatenate([m.desired_speed_mm_s for m in parts])
    dt = float(t[1] - t[0])
    speed = window_speed(t, x, y)
    every = max(1, round(1.0 / (TRACE_HZ * dt)))
    width = max(1, round(0.1 / dt))  # the paper's 0.1 s moving average (2.5)
    rate = np.convolve(np.degrees(np.gradient(heading, t)), np.ones(width) / width, mode="same")
    turn_steps, speed_steps = round(protocol.turn_window_s / dt), round(protocol.speed_window_s / dt)
    for onset, stimulus in zip(onsets, schedule, strict=True):
        i0 = round(onset / dt)  # pose k is the state after step k + 1, so pose i0 - 1 is at the onset
        window = slice(i0 - every * before, i0 + every * after, every)
        if isinstance(stimulus, AntennaStimulus):
            out.beetle.append(beetle_id)
            out.side.append(stimulus.side.value)
            out.frequency_hz.append(stimulus.frequency_hz)
            out.angle_deg.append(math.degrees(heading[i0 + turn_steps - 1] - heading[i0 - 1]))
            out.commanded_angle_deg.append(float(desired_yaw[i0 : i0 + turn_steps].sum() * dt))
            out.yaw_traces.append(rate[window])
        else:
            gain = speed[i0 : i0 + speed_steps].mean() - speed[i0 - speed_steps : i0].mean()
            out.elytra_gain_mm_s.append(float(gain))
            wanted = desired_speed[i0 : i0 + speed_steps].mean() - desired_speed[i0 - speed_steps : i0].mean()
            out.commanded_elytra_gain_mm_s.append(float(wanted))
            out.speed_traces.append(speed[window])
    # The same stimuli as the paper measured them; the capture's stream is its own, so the
    # beetle's draws and the true-pose measures are those of a run without it.
    seen = captured_trajectory(protocol.capture, np.random.default_rng([seed, beetle_id, 2]), t, x, y, heading)
    antenna = [o for o, s in zip(onsets, schedule, strict=True) if isinstance(s, AntennaStimulus)]
    elytra = [o for o, s in zip(onsets, schedule, strict=True) if not isinstance(s, AntennaStimulus)]
    out.captured_angle_deg.extend(capture_turning_angles(seen[:, 0], seen[:, 3], antenna, protocol.turn_window_s))
    out.captured_elytra_gain_mm_s.extend(capture_speed_gains(seen[:, 0], seen[:, 1:3], elytra, protocol.speed_window_s))
    out.simulated_s = float(t[-1])
    out.unstable = beetle.walker.unstable
    return out


_WORKER_BEETLE = None


def characterize_unit(job) -> CharacterizationResult:
    """One executor unit: one beetle's characterisation (the worker builds its beetle once)."""
    global _WORKER_BEETLE
    protocol, params, drive_map, backend, beetle_id, population_seed, seed = job
    key = pickle.dumps((backend, population_seed, params, drive_map))  # a reused worker may get another
    if _WORKER_BEETLE is None or _WORKER_BEETLE[0] != key:
        from beetle_sim.beetle import make_beetle

        _WORKER_BEETLE = (key, make_beetle(backend, population_seed, params, drive_map))
    return characterize_beetle(protocol, _WORKER_BEETLE[1], beetle_id, population_seed, seed)


def run_characterization(
    protocol: CharacterizationProtocol,
    beetle,
    population_seed: int = 0,
    seed: int = 0,
    executor=None,
    progress=None,
) -> CharacterizationResult:
    """Run ``protocol`` on beetles 0..beetles-1 of ``population_seed``; ``seed`` drives schedules
    and behaviour. On a parallel ``executor`` (``beetle_sim.executor``) the beetles run as Ray
    tasks; results are merged in beetle order, identical to a serial run."""
    out = CharacterizationResult()
    ids = range(protocol.beetles)
    if executor is None or executor.local:
        parts = (characterize_beetle(protocol, beetle, bid, population_seed, seed) for bid in ids)
        for done, part in enumerate(parts, 1):
            out.extend(part)
            if progress is not None:
                progress(done, protocol.beetles)
        return out
    backend = beetle.walker.backend
    jobs = [(protocol, beetle.params, beetle.drive_map, backend, bid, population_seed, seed) for bid in ids]
    parts: dict[int, CharacterizationResult] = {}
    for i, part in executor.stream(characterize_unit, jobs):
        parts[i] = part
        if progress is not None:
            progress(len(parts), protocol.beetles)
    for bid in ids:
        out.extend(parts[bid])
    return out
