"""Central pattern generator: descending drive in, 18 joint targets out, a chunk at a time.

The CPG is the coupled phase-oscillator network used for insect models (FlyGym/NeuroMechFly v2,
literature.md)::

    dθᵢ/dt = 2πν + Σⱼ wᵢⱼ sin(θⱼ − θᵢ − φᵢⱼ),      drᵢ/dt = α (Rᵢ − rᵢ)

with tripod phase biases φᵢⱼ ∈ {0, π}. All legs share one stride frequency ν, as measured in
turning cockroaches (Jindrich & Full 1999), so each phase splits into a common stride phase
Φ(t) = ∫ 2πν dt, integrated exactly as a cumulative sum over the chunk, plus per-leg offsets
δᵢ whose coupling dynamics do not depend on ν and are integrated with scipy until they lock.
Turning comes from per-side stroke amplitudes Rᵢ (amplitude asymmetry, not frequency:
Jindrich & Full 1999), as in FlyGym's hybrid turning controller.

Each leg's phase and amplitude set a foot path in the thorax frame (stance: a straight stroke
backwards at the floor; swing: a raised return), and ``LegKinematics.inverse`` turns the feet
into joint targets. Everything is computed for a whole chunk of physics steps in numpy, so the
physics can be stepped in C (``mujoco.rollout``) with no Python on the per-step path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.signal import lfilter

from beetle_sim.anatomy import LEG_NAMES, Anatomy
from beetle_sim.kinematics import LegKinematics
from beetle_sim.validation import check_range as _check

_LOCKED_RAD = 1e-6
"""Offsets closer than this to the tripod pattern count as locked."""

TRIPOD_A = ("L1", "R2", "L3")
"""Legs of the first tripod; the others step in antiphase (Graber's Blaps footprints)."""


@dataclass(frozen=True)
class Drive:
    """Descending drive from the brain to the thoracic CPG, both terms dimensionless.

    ``forward`` in [-1, 1]: stepping effort (negative walks backwards); ``turn`` in [-1, 1]:
    positive turns left (counter-clockwise, positive yaw, the paper's sign).
    """

    forward: float = 0.6
    """Default ~25 mm/s on the flat. Assumption: no free-walking speed is published for Z. morio;
    Table S2's speeds under control (9-24 mm/s) are the only figures (literature.md)."""
    turn: float = 0.0

    def __post_init__(self) -> None:
        _check("Drive.forward", self.forward, -1.0, 1.0)
        _check("Drive.turn", self.turn, -1.0, 1.0)


def side_drives(forward: np.ndarray, turn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-side drives (left, right) in [-1, 1]: the outside legs push harder in a turn."""
    return np.clip(forward - turn, -1.0, 1.0), np.clip(forward + turn, -1.0, 1.0)


@dataclass(frozen=True)
class GaitParams:
    """CPG and foot-path parameters. No Z. morio gait data exist (protocol.md "Open")."""

    max_stride_hz: float = 7.0
    """Stride frequency at full drive. Assumption: below the 13 Hz of running cockroaches
    (Full & Tu 1990) for this slower walker; frequency rises in proportion to drive."""
    max_stroke_mm: float = 6.0
    """Stroke length at full drive. Assumption: ~1/4 body length."""
    duty_factor: float = 0.5
    """Stance fraction of a stride; tripod gaits run at <= 0.5 (Ting et al. 1994)."""
    swing_height_mm: float = 1.2
    """Foot lift during swing; assumption."""
    press_mm: float = 0.4
    """Stance target below the floor so the servos bear the weight; assumption."""
    coupling: float = 20.0
    """Oscillator coupling wᵢⱼ, 1/s; assumption: locks the tripod within ~0.3 s."""
    amplitude_rate: float = 20.0
    """α of the amplitude dynamics, 1/s; assumption: strokes follow the drive in ~50 ms."""

    def __post_init__(self) -> None:
        _check("GaitParams.max_stride_hz", self.max_stride_hz, 0.1, 30.0)
        _check("GaitParams.max_stroke_mm", self.max_stroke_mm, 0.1, 20.0)
        _check("GaitParams.duty_factor", self.duty_factor, 0.2, 0.9)
        _check("GaitParams.swing_height_mm", self.swing_height_mm, 0.0, 5.0)
        _check("GaitParams.press_mm", self.press_mm, 0.0, 2.0)
        _check("GaitParams.coupling", self.coupling, 0.0, 1e3)
        _check("GaitParams.amplitude_rate", self.amplitude_rate, 0.1, 1e3)


def tripod_bias() -> np.ndarray:
    """φᵢⱼ: 0 within a tripod, π across tripods; (6, 6) in ``LEG_NAMES`` order."""
    group = np.array([0.0 if name in TRIPOD_A else math.pi for name in LEG_NAMES])
    return group[None, :] - group[:, None]


class CPG:
    """The oscillator network's state and its chunk-wise integration."""

    def __init__(self, anatomy: Anatomy, params: GaitParams | None = None):
        self.params = params or GaitParams()
        self.kinematics = LegKinematics(anatomy)
        self.bias = tripod_bias()
        self.left = np.array([name[0] == "L" for name in LEG_NAMES])
        self.reset()

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Start from rest: zero stroke, offsets at the tripod lock or randomly perturbed."""
        self.stride_phase = 0.0
        self.offsets = self.bias[0] % (2 * math.pi)
        if rng is not None:
            self.offsets = (self.offsets + rng.uniform(-1.0, 1.0, 6)) % (2 * math.pi)
        self.strokes = np.zeros(6)

    def _offsets_rhs(self, _t: float, delta: np.ndarray) -> np.ndarray:
        diff = delta[None, :] - delta[:, None] - self.bias
        return self.params.coupling * np.sin(diff).sum(axis=1)

    def lock_error(self) -> float:
        """Largest deviation (rad) of the leg phase offsets from the tripod pattern."""
        diff = self.offsets[None, :] - self.offsets[:, None] - self.bias
        return float(np.abs((diff + math.pi) % (2 * math.pi) - math.pi).max())

    def advance(self, forward: np.ndarray, turn: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Integrate over len(forward) steps of dt with the drive held over each step.

        Returns each step's leg phases (n, 6) and signed strokes (n, 6), after the step.
        """
        p = self.params
        n = len(forward)
        left_drive, right_drive = side_drives(np.asarray(forward, float), np.asarray(turn, float))
        activity = np.maximum(np.abs(left_drive), np.abs(right_drive))
        stride = self.stride_phase + np.cumsum(2 * math.pi * p.max_stride_hz * activity * dt)

        times = dt * np.arange(1, n + 1)
        if self.lock_error() < _LOCKED_RAD:
            offsets = np.broadcast_to(self.offsets, (n, 6))
        else:
            sol = solve_ivp(self._offsets_rhs, (0.0, times[-1]), self.offsets, t_eval=times, rtol=1e-7, atol=1e-9)
            offsets = sol.y.T
        # Exact discretisation of dr/dt = α(R − r) for a drive held over each step.
        target = p.max_stroke_mm * np.where(self.left, left_drive[:, None], right_drive[:, None])
        strokes = _first_order(target, self.strokes, math.exp(-p.amplitude_rate * dt))

        self.stride_phase = float(stride[-1] % (2 * math.pi))
        self.offsets = offsets[-1] % (2 * math.pi)
        if self.lock_error() < _LOCKED_RAD:  # converged: snap to the exact pattern, stop integrating
            self.offsets = (self.offsets[0] + self.bias[0]) % (2 * math.pi)
        self.strokes = strokes[-1].copy()
        return (stride[:, None] + offsets) % (2 * math.pi), strokes

    def joint_targets(self, phases: np.ndarray, strokes: np.ndarray) -> np.ndarray:
        """Joint targets (n, 18) for leg phases and strokes (n, 6)."""
        return self.kinematics.inverse(self.feet(phases, strokes))

    def feet(self, phases: np.ndarray, strokes: np.ndarray) -> np.ndarray:
        """Foot targets (n, 6, 3) in the thorax frame."""
        p = self.params
        u = phases / (2 * math.pi)
        stance = u < p.duty_factor
        w = np.where(stance, 0.0, (u - p.duty_factor) / (1 - p.duty_factor))
        along = np.where(stance, 0.5 - u / p.duty_factor, -0.5 + (1 - np.cos(math.pi * w)) / 2)
        # Lift scales with the stroke so a beetle with no drive stands still on all six feet.
        lift_scale = np.clip(np.abs(strokes) / (0.1 * p.max_stroke_mm), 0.0, 1.0)
        lift = np.where(stance, 0.0, p.swing_height_mm * np.sin(math.pi * w)) * lift_scale
        feet = np.broadcast_to(self.kinematics.neutral_foot, (*phases.shape, 3)).copy()
        feet[..., 0] += strokes * along
        feet[..., 2] += lift - p.press_mm
        return feet


def _first_order(target: np.ndarray, start: np.ndarray, keep: float) -> np.ndarray:
    """r[k] = keep·r[k-1] + (1-keep)·target[k], from r[-1] = start; vectorised via lfilter."""
    y, _ = lfilter([1 - keep], [1, -keep], target, axis=0, zi=(keep * start)[None, :])
    return y
