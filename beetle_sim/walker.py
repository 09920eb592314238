"""The beetle on the floor: MuJoCo physics driven by the CPG, advanced a chunk at a time.

For each chunk the CPG computes every physics step's joint targets in numpy, then
``mujoco.rollout`` steps the whole chunk in C; Python never runs per physics step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from beetle_sim.anatomy import Anatomy
from beetle_sim.body import SimOptions, actuator_names, build_scene_spec
from beetle_sim.gait import CPG, GaitParams

_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


@dataclass(frozen=True)
class Pose:
    """Thorax pose samples: time (s), x, y, z (mm) in floor coordinates, heading (rad, CCW+)."""

    time_s: np.ndarray
    x_mm: np.ndarray
    y_mm: np.ndarray
    z_mm: np.ndarray
    heading_rad: np.ndarray


def quat_heading(quat: np.ndarray) -> np.ndarray:
    """Yaw (rad) of unit quaternions (..., 4) in MuJoCo's (w, x, y, z) order."""
    w, x, y, z = np.moveaxis(quat, -1, 0)
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


class Walker:
    """One simulated beetle walking on the Styrofoam sheet."""

    backend = "physics"

    def __init__(
        self,
        anatomy: Anatomy | None = None,
        options: SimOptions | None = None,
        gait: GaitParams | None = None,
    ):
        self.anatomy = anatomy or Anatomy()
        self.options = options or SimOptions()
        self.model = build_scene_spec(self.anatomy, self.options).compile()
        self.data = mujoco.MjData(self.model)
        self.cpg = CPG(self.anatomy, gait)
        self.dt = self.model.opt.timestep
        # Names resolved once: the CPG emits targets in actuator_names() order.
        self._ctrl_order = np.array([self.model.actuator(name).id for name in actuator_names()])
        root = self.model.joint("root")
        qpos_start = mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_TIME)
        self._pos = slice(qpos_start + root.qposadr[0], qpos_start + root.qposadr[0] + 3)
        self._quat = slice(self._pos.stop, self._pos.stop + 4)
        self._stand = self.model.key("stand").id
        self.state_size = mujoco.mj_stateSize(self.model, _STATE)
        self.on_states = None
        """Optional callback given each chunk's physics states (n, nstate), e.g. for video."""
        self.reset()

    def reset(self, seed: int | None = None, xy_mm=None, heading_rad: float = 0.0) -> None:
        """Stand still in the neutral stance; a seed perturbs the oscillators' starting phases.

        ``xy_mm`` (default: the arena's spawn point) and ``heading_rad`` place the thorax.
        """
        mujoco.mj_resetDataKeyframe(self.model, self.data, self._stand)
        adr = self.model.joint("root").qposadr[0]
        if xy_mm is not None:
            self.data.qpos[adr : adr + 2] = xy_mm
        self.data.qpos[adr + 3 : adr + 7] = [math.cos(heading_rad / 2), 0.0, 0.0, math.sin(heading_rad / 2)]
        mujoco.mj_forward(self.model, self.data)
        self.cpg.reset(None if seed is None else np.random.default_rng(seed))
        self.unstable = False

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    def controls(self, forward: np.ndarray, turn: np.ndarray) -> np.ndarray:
        """Advance the CPG over len(forward) steps and return their controls (n, nu)."""
        phases, strokes = self.cpg.advance(forward, turn, self.dt)
        targets = self.cpg.joint_targets(phases, strokes)
        control = np.empty((len(forward), self.model.nu))
        control[:, self._ctrl_order] = targets
        return control

    def step_controls(self, control: np.ndarray) -> np.ndarray:
        """Step the physics through precomputed controls (n, nu); return the states (n, nstate)."""
        start = np.empty(self.state_size)
        mujoco.mj_getState(self.model, self.data, start, _STATE)
        states, _ = rollout.rollout(
            self.model,
            self.data,
            start[None],
            control[None],
            initial_warmstart=self.data.qacc_warmstart[None],
        )
        states = states[0]
        mujoco.mj_setState(self.model, self.data, states[-1], _STATE)
        self.data.ctrl[:] = control[-1]
        mujoco.mj_forward(self.model, self.data)
        if not np.all(np.isfinite(states[-1])):
            self.unstable = True
        if self.on_states is not None:
            self.on_states(states)
        return states

    def advance(self, forward, turn) -> Pose:
        """Walk len(forward) physics steps with the per-step drive given; return every pose."""
        forward = np.asarray(forward, dtype=float)
        turn = np.broadcast_to(np.asarray(turn, dtype=float), forward.shape)
        states = self.step_controls(self.controls(forward, turn))
        return self.pose_of(states)

    def pose_of(self, states: np.ndarray) -> Pose:
        pos = states[:, self._pos]
        return Pose(states[:, 0], pos[:, 0], pos[:, 1], pos[:, 2], quat_heading(states[:, self._quat]))

    def walk(self, seconds: float, forward: float, turn: float, chunk_s: float = 1.0) -> Pose:
        """Walk for ``seconds`` at a constant drive; poses at every physics step."""
        n_total = round(seconds / self.dt)
        chunk = max(1, round(chunk_s / self.dt))
        parts = []
        for start in range(0, n_total, chunk):
            n = min(chunk, n_total - start)
            parts.append(self.advance(np.full(n, forward), np.full(n, turn)))
        return Pose(*(np.concatenate([getattr(p, f) for p in parts]) for f in Pose.__dataclass_fields__))


def window_speed(time_s: np.ndarray, x_mm: np.ndarray, y_mm: np.ndarray, window_s: float = 0.1) -> np.ndarray:
    """Speed (mm/s) at each sample: displacement across a centred ``window_s`` window.

    The paper's "instantaneous linear speed" is the mean speed within a 100 ms window (2.5).
    """
    dt = float(np.median(np.diff(time_s)))
    half = max(1, round(window_s / (2 * dt)))
    idx = np.arange(len(time_s))
    ahead, behind = np.minimum(idx + half, len(idx) - 1), np.maximum(idx - half, 0)
    span = time_s[ahead] - time_s[behind]
    return np.hypot(x_mm[ahead] - x_mm[behind], y_mm[ahead] - y_mm[behind]) / np.where(span > 0, span, np.inf)


def summarize(pose: Pose) -> dict[str, float]:
    """Mean speed (100 ms windows), mean heading rate (the drift at zero turn), distance."""
    heading = np.unwrap(pose.heading_rad)
    duration = float(pose.time_s[-1] - pose.time_s[0])
    return {
        "mean_speed_mm_s": float(window_speed(pose.time_s, pose.x_mm, pose.y_mm).mean()),
        "heading_drift_deg_per_s": math.degrees(float(heading[-1] - heading[0])) / duration,
        "distance_mm": float(np.hypot(np.diff(pose.x_mm), np.diff(pose.y_mm)).sum()),
        "net_displacement_mm": float(math.hypot(pose.x_mm[-1] - pose.x_mm[0], pose.y_mm[-1] - pose.y_mm[0])),
        "mean_height_mm": float(pose.z_mm.mean()),
        "min_height_mm": float(pose.z_mm.min()),
    }
