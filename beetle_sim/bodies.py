"""What a beetle's body is to the rest of the simulator: desired motion in, poses out.

``Body`` is the protocol both backends follow, for K bodies at once (rows): the MuJoCo hexapod
(``PhysicsBody``: the drive map turns desired motion into the CPG's drive, ``Walker`` steps the
physics) and the reduced planar kinematics (``beetle_sim.reduced.ReducedBody``). A GPU backend
(MJWarp stepping the same MJCF) would be a third ``Body``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Protocol

import numpy as np

from beetle_sim.drive_map import DriveMap
from beetle_sim.walker import Pose, Walker


@dataclass(frozen=True)
class BodyMotion:
    """The poses of m bodies over a stretch, (m, n) at the body's step, and how it ended."""

    x_mm: np.ndarray
    y_mm: np.ndarray
    heading_rad: np.ndarray
    z_mm: np.ndarray
    drive: np.ndarray
    """(m, 2) the CPG's (forward, turn) drive at each body's last step."""
    unstable: np.ndarray
    """(m,) the physics blew up during the stretch (its poses are then meaningless)."""


class Body(Protocol):
    backend: str
    dt: float
    num_bodies: int

    def reset(self, seed: int | None = None, xy_mm=None, heading_rad: float = 0.0, index: int = 0) -> None:
        """Place body ``index`` at rest; a seed perturbs what the backend randomises."""

    def start_move(self, rows, speed_mm_s, yaw_deg_s, steps) -> Callable[[], BodyMotion]:
        """Walk bodies ``rows`` ``steps[j]`` steps each under the desired motion (m, max steps);
        samples past a body's steps repeat its last pose. Begun here; the call returned waits for
        it and gives the motion. Meanwhile other rows may be stepped or reset."""


@functools.cache
def _blas_controller():
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


class PhysicsBody:
    """K MuJoCo hexapods: drive map -> CPG -> ``mujoco.rollout`` (``Walker``)."""

    backend = "physics"

    def __init__(self, drive_map: DriveMap, walker: Walker | None = None, num_bodies: int = 1):
        self.drive_map = drive_map
        self.walker = walker or Walker(num_bodies=num_bodies)
        self.num_bodies = self.walker.num_bodies
        self.dt = self.walker.dt

    def reset(self, seed: int | None = None, xy_mm=None, heading_rad: float = 0.0, index: int = 0) -> None:
        self.walker.reset(seed=seed, xy_mm=xy_mm, heading_rad=heading_rad, index=index)

    def start_move(self, rows, speed_mm_s, yaw_deg_s, steps) -> Callable[[], BodyMotion]:
        rows, steps = np.asarray(rows, dtype=int), np.asarray(steps, dtype=int)
        speed_mm_s, yaw_deg_s = np.broadcast_arrays(np.asarray(speed_mm_s, float), np.asarray(yaw_deg_s, float))
        # The bodies go to the physics threads a group at a time (one body per thread), each
        # group as soon as its drive and controls are computed: the next groups' are computed
        # here while the first ones step (the rollout releases the GIL). Every body's numbers
        # are its own, so the grouping changes no result. All at once, the threads waited for
        # every body's controls: 0.66-0.70 of the bare replay in `beetle-sim bench` against
        # 0.79-0.88 in groups (docs/measured.md).
        threads = self.walker.threads
        size = threads if threads > 1 else max(len(rows), 1)
        groups = [np.arange(g, min(g + size, len(rows))) for g in range(0, len(rows), size)] or [np.arange(0)]
        forward, turn = np.empty(speed_mm_s.shape), np.empty(speed_mm_s.shape)
        waits = []
        # BLAS threads left spinning after the drive map's matrix products would take the cores
        # the physics threads need (measured: 1.2x instead of 1.8x on 2 cores); one is enough here.
        with _blas_controller().limit(limits=1, user_api="blas"):
            for group in groups:
                forward[group], turn[group] = self.drive_map(speed_mm_s[group], yaw_deg_s[group])
                waits.append(self.walker.start_many(rows[group], forward[group], turn[group], steps[group]))

        def finish_walk() -> Pose:
            poses = [wait() for wait in waits]  # the groups are consecutive rows, in order
            return Pose(**{f.name: np.concatenate([getattr(p, f.name) for p in poses]) for f in fields(Pose)})

        last = np.arange(len(rows)), steps - 1

        def finish() -> BodyMotion:
            pose = finish_walk()
            return BodyMotion(
                x_mm=pose.x_mm,
                y_mm=pose.y_mm,
                heading_rad=pose.heading_rad,
                z_mm=pose.z_mm,
                drive=np.c_[forward[last], turn[last]],
                unstable=self.walker.unstable_bodies[rows].copy(),
            )

        return finish
