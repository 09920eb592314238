"""Stimulus-driven beetles: the response model commands motion and the body produces what a
camera would see (``Body``: the MuJoCo hexapod through the learned drive map, or the reduced
planar kinematics).

``Beetles`` is K of them stepped together (the batch axis every layer shares); ``Beetle`` is one,
K = 1, with the one-beetle API.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beetle_sim.bodies import Body, BodyMotion, PhysicsBody
from beetle_sim.drive_map import DriveMap, load_drive_map
from beetle_sim.response import (
    BeetleTraits,
    ResponseModel,
    ResponseParams,
    SessionState,
    StimulusEvent,
    draw_traits,
    load_response_params,
)
from beetle_sim.stimuli import Stimulus
from beetle_sim.validation import check_count, check_range
from beetle_sim.walker import Pose, Walker

BACKENDS = ("physics", "reduced")
"""How the body is simulated: the MuJoCo hexapod (default), or the reduced planar kinematics
driven by the calibrated drive -> motion map (``beetle_sim.reduced``), for fast RL."""


def check_backend(backend) -> str:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be 'physics' or 'reduced', got {backend!r}")
    return backend


def make_body(
    backend: str, drive_map: DriveMap, num_bodies: int = 1, walker: Walker | None = None, threads: int | None = None
) -> Body:
    """The body of K beetles; ``threads`` (physics only) steps them on that many cores (default: all)."""
    check_backend(backend)
    if backend == "reduced":
        from beetle_sim.reduced import ReducedBody

        return ReducedBody(drive_map, num_bodies=num_bodies)
    return PhysicsBody(drive_map, walker=walker or Walker(num_bodies=num_bodies, threads=threads))


@dataclass(frozen=True)
class Motion:
    """A stretch of a trial: the body's poses and what the CNS asked for, per body step."""

    pose: Pose
    desired_yaw_deg_s: np.ndarray
    desired_speed_mm_s: np.ndarray
    drive: tuple[float, float]
    """The CPG's (forward, turn) drive at the last step."""
    unstable: bool


class Beetles:
    """K virtual beetles (by population seed and id), each with its session, on the floor."""

    def __init__(
        self,
        num: int = 1,
        backend: str = "physics",
        population_seed: int = 0,
        params: ResponseParams | None = None,
        drive_map: DriveMap | None = None,
        body: Body | None = None,
        threads: int | None = None,
    ):
        self.num = check_count("num", num, 1, 10_000_000)
        self.params = params or load_response_params()
        self.drive_map = drive_map or load_drive_map()
        self.body = body or make_body(backend, self.drive_map, num, threads=threads)
        if self.body.num_bodies != self.num:
            raise ValueError(f"the body holds {self.body.num_bodies} beetles, expected {self.num}")
        self.backend = self.body.backend
        self.dt = self.body.dt
        self.population_seed = population_seed
        self.session = SessionState(self.num)
        self.cns = ResponseModel(self.params, self.session, self.dt)
        for k in range(self.num):
            self.select(k, 0)

    def select(self, k: int, beetle_id: int, new_session: bool = True) -> None:
        """Make row ``k`` beetle ``beetle_id``; a new session forgets all attenuation."""
        self.cns.set_traits(k, draw_traits(self.params, beetle_id, self.population_seed))
        if new_session:
            self.session.clear([k])

    def start_trial(self, k: int, seed: int, xy_mm=None, heading_rad: float = 0.0, rest_s: float = 0.0) -> None:
        """Place beetle ``k``, rest it first if asked, and start a trial's free behaviour."""
        self.session.rest(rest_s, self.params, [k])
        self.body.reset(seed=seed, xy_mm=xy_mm, heading_rad=heading_rad, index=k)
        beetle_id = int(self.cns.beetle_id[k])
        self.cns.start_trial(k, np.random.default_rng([int(seed), beetle_id, int(self.population_seed), 0x57EB]))

    def stimulate(self, rows, stimuli: list[Stimulus]) -> tuple[np.ndarray, np.ndarray]:
        """Deliver one stimulus to each of ``rows`` now; the responses' amplitudes."""
        return self.cns.deliver(rows, stimuli)

    def steps_for(self, seconds) -> np.ndarray:
        """Whole body steps in ``seconds`` (at least one)."""
        return np.maximum(1, np.round(np.asarray(seconds, dtype=float) / self.dt).astype(int))

    def advance(self, rows, steps) -> tuple[BodyMotion, np.ndarray, np.ndarray]:
        """Walk ``rows`` on for ``steps[j]`` body steps each; the poses and the desired yaw and speed."""
        return self.start_advance(rows, steps)()

    def start_advance(self, rows, steps):
        """``advance`` begun (the bodies step on the body's threads); the call returned waits
        for it. Meanwhile the other rows may be stepped, started or reset."""
        yaw, speed = self.cns.advance(rows, steps)
        finish = self.body.start_move(rows, speed, yaw, steps)
        return lambda: (finish(), yaw, speed)


class Beetle:
    """One virtual beetle (K = 1 of ``Beetles``) with its session state, on the floor."""

    def __init__(
        self,
        beetle_id: int = 0,
        population_seed: int = 0,
        params: ResponseParams | None = None,
        drive_map: DriveMap | None = None,
        walker: Walker | None = None,
        backend: str = "physics",
    ):
        drive_map = drive_map or load_drive_map()
        body = make_body(backend, drive_map, 1, walker=walker)
        self.batch = Beetles(1, backend, population_seed, params, drive_map, body)
        self.params, self.drive_map, self.population_seed = self.batch.params, drive_map, population_seed
        self.select(beetle_id)
        self.start_trial(seed=0)

    @property
    def body(self) -> Body:
        return self.batch.body

    @property
    def walker(self):
        """The physics ``Walker`` (or the reduced body itself)."""
        return getattr(self.body, "walker", self.body)

    @property
    def session(self) -> SessionState:
        return self.batch.session

    @property
    def cns(self) -> ResponseModel:
        return self.batch.cns

    @property
    def traits(self) -> BeetleTraits:
        return self.batch.cns.traits[0]

    def select(self, beetle_id: int, new_session: bool = True) -> None:
        """Make this beetle ``beetle_id``; a new session forgets all attenuation."""
        self.batch.select(0, beetle_id, new_session)

    @property
    def beetle_id(self) -> int:
        return self.traits.beetle_id

    def start_trial(self, seed: int, xy_mm=None, heading_rad: float = 0.0, rest_s: float = 0.0) -> None:
        """Place the beetle, rest it first if asked, and start a trial's free behaviour."""
        self.batch.start_trial(0, seed, xy_mm, heading_rad, rest_s)

    @property
    def time_s(self) -> float:
        """Time since the trial started."""
        return float(self.cns.time_s[0])

    def stimulate(self, stimulus: Stimulus) -> StimulusEvent:
        """Deliver a stimulus now."""
        time_s = self.time_s
        yaw, speed = self.batch.stimulate([0], [stimulus])
        return StimulusEvent(time_s, stimulus, float(yaw[0]), float(speed[0]))

    def advance(self, seconds: float) -> Motion:
        """Walk on for ``seconds`` (rounded to whole body steps, at least one)."""
        check_range("seconds", seconds, 1e-9, 1e6)
        steps = self.batch.steps_for([seconds])
        start = self.time_s
        motion, yaw, speed = self.batch.advance([0], steps)
        n = int(steps[0])
        times = start + self.dt * np.arange(1, n + 1)
        pose = Pose(times, motion.x_mm[0, :n], motion.y_mm[0, :n], motion.z_mm[0, :n], motion.heading_rad[0, :n])
        return Motion(
            pose, yaw[0, :n], speed[0, :n], tuple(float(v) for v in motion.drive[0]), bool(motion.unstable[0])
        )

    @property
    def dt(self) -> float:
        return self.batch.dt


def make_beetle(
    backend: str = "physics",
    population_seed: int = 0,
    params: ResponseParams | None = None,
    drive_map: DriveMap | None = None,
) -> Beetle:
    """A beetle on the named body backend; both share the response model and the drive map."""
    return Beetle(population_seed=population_seed, params=params, drive_map=drive_map, backend=check_backend(backend))
