"""The beetle on the floor: MuJoCo physics driven by the CPG, advanced a chunk at a time.

For each chunk the CPG computes every physics step's joint targets in numpy, then
``mujoco.rollout`` steps the whole chunk in C; Python never runs per physics step.
"""

from __future__ import annotations

import math
import os
import queue
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from beetle_sim.anatomy import Anatomy
from beetle_sim.body import SimOptions, actuator_names, build_scene_spec
from beetle_sim.gait import CPG, GaitParams
from beetle_sim.validation import check_count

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
    """K simulated beetle bodies on the Styrofoam sheet, stepped together (K = 1 by default).

    Each body has its own CPG and physics state. ``start_many`` computes every body's controls
    and steps each through ``mujoco.rollout`` on a pool of ``threads`` (the rollout releases the
    GIL, so the bodies run on all cores); one rollout call per body keeps that body's solver
    warm-start its own, so a body's trajectory is bit-identical whatever else is in the batch
    and however its time is chunked (``tests/test_walk.py``). ``advance`` and ``walk`` are the
    one-body API on body 0.
    """

    backend = "physics"

    def __init__(
        self,
        anatomy: Anatomy | None = None,
        options: SimOptions | None = None,
        gait: GaitParams | None = None,
        num_bodies: int = 1,
        threads: int | None = None,
    ):
        check_count("num_bodies", num_bodies, 1, 100_000)
        self.anatomy = anatomy or Anatomy()
        self.options = options or SimOptions()
        self.model = build_scene_spec(self.anatomy, self.options).compile()
        self.data = mujoco.MjData(self.model)
        """Body 0's state after each advance (rendering and inspection read it)."""
        self.num_bodies = num_bodies
        self.cpgs = [CPG(self.anatomy, gait) for _ in range(num_bodies)]
        self.dt = self.model.opt.timestep
        # Names resolved once: the CPG emits targets in actuator_names() order.
        self._ctrl_order = np.array([self.model.actuator(name).id for name in actuator_names()])
        root = self.model.joint("root")
        qpos_start = mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_TIME)
        self._pos = slice(qpos_start + root.qposadr[0], qpos_start + root.qposadr[0] + 3)
        self._quat = slice(self._pos.stop, self._pos.stop + 4)
        self._stand = self.model.key("stand").id
        self.state_size = mujoco.mj_stateSize(self.model, _STATE)
        self.states = np.zeros((num_bodies, self.state_size))
        self.warmstart = np.zeros((num_bodies, self.model.nv))
        self.unstable_bodies = np.zeros(num_bodies, dtype=bool)
        if threads is None:
            threads = min(num_bodies, os.cpu_count() or 1)
        check_count("threads", threads, 1, 1024)
        self.threads = threads
        self._scratch = [mujoco.MjData(self.model) for _ in range(threads)]
        self._reset_data = mujoco.MjData(self.model)
        self._pool = ThreadPoolExecutor(threads, thread_name_prefix="beetle-physics") if threads > 1 else None
        self._free: queue.SimpleQueue = queue.SimpleQueue()  # the scratch datas not in use
        for data in self._scratch:
            self._free.put(data)
        self.on_states = None
        """Optional callback given body 0's physics states of each chunk (n, nstate), e.g. for video."""
        self.on_roll = None
        """Optional callback given (start state, warm-start, controls) of every chunk a body steps
        (``beetle-sim bench`` replays them through a bare rollout: the same bodies' ceiling)."""
        for index in range(num_bodies):
            self.reset(index=index)

    @property
    def cpg(self) -> CPG:
        return self.cpgs[0]

    @property
    def unstable(self) -> bool:
        """Body 0 went unstable (non-finite state, or MuJoCo reset it: time ran backwards)."""
        return bool(self.unstable_bodies[0])

    def reset(self, seed: int | None = None, xy_mm=None, heading_rad: float = 0.0, index: int = 0) -> None:
        """Stand body ``index`` still in the neutral stance; a seed perturbs its oscillators' phases.

        ``xy_mm`` (default: the arena's spawn point) and ``heading_rad`` place the thorax.
        """
        data = self._reset_data  # never a scratch data: bodies may be stepping meanwhile
        mujoco.mj_resetDataKeyframe(self.model, data, self._stand)
        adr = self.model.joint("root").qposadr[0]
        if xy_mm is not None:
            data.qpos[adr : adr + 2] = xy_mm
        data.qpos[adr + 3 : adr + 7] = [math.cos(heading_rad / 2), 0.0, 0.0, math.sin(heading_rad / 2)]
        mujoco.mj_forward(self.model, data)
        mujoco.mj_getState(self.model, data, self.states[index], _STATE)
        self.warmstart[index] = data.qacc_warmstart
        self.cpgs[index].reset(None if seed is None else np.random.default_rng(seed))
        self.unstable_bodies[index] = False
        if index == 0:
            self._sync_body0()

    def _sync_body0(self) -> None:
        mujoco.mj_setState(self.model, self.data, self.states[0], _STATE)
        self.data.qacc_warmstart[:] = self.warmstart[0]
        mujoco.mj_forward(self.model, self.data)

    @property
    def time_s(self) -> float:
        return float(self.states[0, 0])

    def controls(self, forward: np.ndarray, turn: np.ndarray, index: int = 0) -> np.ndarray:
        """Advance body ``index``'s CPG over len(forward) steps and return their controls (n, nu)."""
        phases, strokes = self.cpgs[index].advance(forward, turn, self.dt)
        targets = self.cpgs[index].joint_targets(phases, strokes)
        control = np.empty((len(forward), self.model.nu))
        control[:, self._ctrl_order] = targets
        return control

    def _many_controls(self, indices: list[int], forward, turn, steps) -> list[np.ndarray]:
        """``controls`` of several bodies; the foot paths and inverse kinematics of bodies with
        the same step count computed together (elementwise, so each body's are its own)."""
        waves = [
            self.cpgs[k].advance(forward[j, : steps[j]], turn[j, : steps[j]], self.dt) for j, k in enumerate(indices)
        ]
        controls: list = [None] * len(indices)
        for n in np.unique(steps):
            group = np.flatnonzero(steps == n)
            phases = np.stack([waves[j][0] for j in group])
            strokes = np.stack([waves[j][1] for j in group])
            control = np.empty((len(group), int(n), self.model.nu))
            control[..., self._ctrl_order] = self.cpg.joint_targets(phases, strokes)
            for i, j in enumerate(group):
                controls[j] = control[i]
        return controls

    def _roll(self, index: int, control: np.ndarray, data: mujoco.MjData) -> np.ndarray:
        """Step body ``index`` through ``control`` (n, nu) on ``data``; return its states (n, nstate)."""
        start = self.states[index]
        if self.on_roll is not None:
            self.on_roll(start.copy(), self.warmstart[index].copy(), control)
        states, _ = rollout.rollout(
            self.model, data, start[None], control[None], initial_warmstart=self.warmstart[index][None]
        )
        states = states[0]
        self.warmstart[index] = data.qacc_warmstart
        times = states[:, 0]
        # MuJoCo resets a diverging simulation inside the rollout (time starts again): that,
        # or any non-finite value, is a blow-up, never a result.
        if not (np.all(np.isfinite(states)) and times[0] > start[0] and np.all(np.diff(times) > 0)):
            self.unstable_bodies[index] = True
        self.states[index] = states[-1]
        return states

    def step_controls(self, control: np.ndarray) -> np.ndarray:
        """Step body 0 through precomputed controls (n, nu); return the states (n, nstate)."""
        data = self._free.get()
        try:
            states = self._roll(0, control, data)
        finally:
            self._free.put(data)
        self._sync_body0()
        self.data.ctrl[:] = control[-1]
        if self.on_states is not None:
            self.on_states(states)
        return states

    def advance(self, forward, turn) -> Pose:
        """Walk body 0 len(forward) physics steps with the per-step drive given; return every pose."""
        forward = np.asarray(forward, dtype=float)
        turn = np.broadcast_to(np.asarray(turn, dtype=float), forward.shape)
        states = self.step_controls(self.controls(forward, turn))
        return self.pose_of(states)

    def start_many(self, indices, forward: np.ndarray, turn: np.ndarray, steps: np.ndarray):
        """Walk bodies ``indices`` ``steps[j]`` physics steps each under drives (m, n_max), begun on
        the thread pool; returns a call that waits and gives the (m, n_max) poses (a body's samples
        past its own steps repeat its last pose). Until then the caller may work on, or reset,
        any other body."""
        indices = [int(i) for i in np.atleast_1d(indices)]
        forward, turn = np.asarray(forward, dtype=float), np.asarray(turn, dtype=float)
        steps = np.asarray(steps, dtype=int)
        n_max = forward.shape[1]
        out = np.empty((len(indices), n_max, self.state_size))

        def run(j: int, control: np.ndarray, data: mujoco.MjData) -> None:
            states = self._roll(indices[j], control, data)
            out[j, : len(control)], out[j, len(control) :] = states, states[-1]

        controls = self._many_controls(indices, forward, turn, steps)
        futures = []
        if self._pool is None:
            for j in range(len(indices)):
                run(j, controls[j], self._scratch[0])
        else:
            # Every body's controls first (numpy, holding the GIL), then only the stepping on
            # the pool (the rollout releases it): one job per body, longest first, each on
            # whichever scratch data is free, so the threads stay busy when step counts differ.
            free = self._free

            def job(j: int) -> None:
                data = free.get()
                try:
                    run(j, controls[j], data)
                finally:
                    free.put(data)

            futures = [self._pool.submit(job, int(j)) for j in np.argsort(-steps, kind="stable")]

        def finish() -> Pose:
            for future in futures:
                future.result()
            if 0 in indices:
                self._sync_body0()
                if self.on_states is not None:
                    j = indices.index(0)
                    self.on_states(out[j, : int(steps[j])])
            return self.pose_of(out)

        return finish

    def pose_of(self, states: np.ndarray) -> Pose:
        pos = states[..., self._pos]
        return Pose(states[..., 0], pos[..., 0], pos[..., 1], pos[..., 2], quat_heading(states[..., self._quat]))

    def walk(self, seconds: float, forward: float, turn: float, chunk_s: float = 1.0) -> Pose:
        """Walk body 0 for ``seconds`` at a constant drive; poses at every physics step.

        The walk ends early if the physics goes unstable (``unstable`` is then set): the poses
        are those of the chunks before the one that blew up, never what came after."""
        n_total = round(seconds / self.dt)
        chunk = max(1, round(chunk_s / self.dt))
        parts = []
        first = self.pose_of(self.states[:1])  # the start: what a blow-up in the first chunk leaves
        for start in range(0, n_total, chunk):
            n = min(chunk, n_total - start)
            pose = self.advance(np.full(n, forward), np.full(n, turn))
            if self.unstable:
                break
            parts.append(pose)
        parts = parts or [first]
        return Pose(*(np.concatenate([getattr(p, f) for p in parts]) for f in Pose.__dataclass_fields__))

    def close(self) -> None:
        """Stop the thread pool (also done when the walker is garbage-collected)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def __del__(self):
        pool = getattr(self, "_pool", None)
        if pool is not None:
            pool.shutdown(wait=False)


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
