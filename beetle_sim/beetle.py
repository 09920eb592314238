"""A stimulus-driven beetle: the response model commands motion, the learned drive map turns it
into CPG drive, and the MuJoCo body produces what a camera would see.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
from beetle_sim.walker import Pose, Walker


@dataclass(frozen=True)
class Motion:
    """A stretch of a trial: the body's poses and what the CNS asked for, per physics step."""

    pose: Pose
    desired_yaw_deg_s: np.ndarray
    desired_speed_mm_s: np.ndarray
    forward_drive: np.ndarray
    turn_drive: np.ndarray


BACKENDS = ("physics", "reduced")
"""How the body is simulated: the MuJoCo hexapod (default), or the reduced planar kinematics
driven by the calibrated drive -> motion map (``beetle_sim.reduced``), for fast RL."""


class Beetle:
    """One virtual beetle (by population seed and id) with its session state, on the floor."""

    def __init__(
        self,
        beetle_id: int = 0,
        population_seed: int = 0,
        params: ResponseParams | None = None,
        drive_map: DriveMap | None = None,
        walker: Walker | None = None,
    ):
        self.params = params or load_response_params()
        self.drive_map = drive_map or load_drive_map()
        self.walker = walker or Walker()
        self.population_seed = population_seed
        self.select(beetle_id)
        self.start_trial(seed=0)

    def select(self, beetle_id: int, new_session: bool = True) -> None:
        """Make this beetle ``beetle_id``; a new session forgets all attenuation."""
        self.traits: BeetleTraits = draw_traits(self.params, beetle_id, self.population_seed)
        if new_session or not hasattr(self, "session"):
            self.session = SessionState()

    @property
    def beetle_id(self) -> int:
        return self.traits.beetle_id

    def start_trial(self, seed: int, xy_mm=None, heading_rad: float = 0.0, rest_s: float = 0.0) -> None:
        """Place the beetle, rest it first if asked, and start a trial's free behaviour."""
        self.session.rest(rest_s, self.params)
        self.walker.reset(seed=seed, xy_mm=xy_mm, heading_rad=heading_rad)
        rng = np.random.default_rng([int(seed), self.beetle_id, int(self.population_seed), 0x57EB])
        self.cns = ResponseModel(self.params, self.traits, self.session, rng, self.walker.dt)

    @property
    def time_s(self) -> float:
        """Time since the trial started."""
        return self.cns.time_s

    def stimulate(self, stimulus: Stimulus) -> StimulusEvent:
        """Deliver a stimulus now."""
        return self.cns.deliver(stimulus)

    def advance(self, seconds: float) -> Motion:
        """Walk on for ``seconds`` (rounded to whole physics steps)."""
        n = max(1, round(seconds / self.walker.dt))
        yaw, speed = self.cns.advance(n)
        forward, turn = self.drive_map(speed, yaw)
        pose = self.walker.advance(forward, turn)
        self.session.recover_to(self.cns.trial_start_clock_s + self.cns.time_s, self.params)
        return Motion(pose, yaw, speed, forward, turn)


def make_beetle(
    backend: str = "physics",
    population_seed: int = 0,
    params: ResponseParams | None = None,
    drive_map: DriveMap | None = None,
) -> Beetle:
    """A beetle on the named body backend; both share the response model and the drive map."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be 'physics' or 'reduced', got {backend!r}")
    walker = None
    if backend == "reduced":
        from beetle_sim.reduced import ReducedBody

        drive_map = drive_map or load_drive_map()
        walker = ReducedBody(drive_map)
    return Beetle(population_seed=population_seed, params=params, drive_map=drive_map, walker=walker)
