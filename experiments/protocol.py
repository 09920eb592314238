"""The paper's navigation experiment (2.4, 2.5) as a reproducible design, and one trial of it.

N beetles (default 19) x 12 trials; the nine Kp x t_update pairs balanced and shuffled across
the whole experiment from one seed; origin and destination swapped between consecutive trials;
a 5-minute rest before every trial after a beetle's first, its attenuation carried over.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field

import numpy as np

from beetle_sim.characterization import capture_speed_gains, capture_turning_angles, speed_gain_onsets
from beetle_sim.controllers.pcontroller import STEER_THRESHOLD_DEG, act_many
from beetle_sim.envs.task import (
    DECISION_CLOCKS,
    DEFAULT_DECISION_CLOCK,
    LOOKAHEAD_MM,
    REST_S,
    T_UPDATES,
    TRIALS_PER_BEETLE,
    UNILATERAL_LIMIT,
)
from beetle_sim.model_files import simulation_files_sha256, source_sha256
from beetle_sim.profiles import DEFAULT_PROFILE, PROFILES, load_profile
from beetle_sim.stimuli import ANTENNA_FREQUENCY_RANGE_HZ

KPS = (0.25, 0.50, 0.75)
PAIRS = tuple((kp, t) for t in T_UPDATES for kp in KPS)
"""The nine control-parameter pairs (2.4)."""
MARKER_LOSS_LIMIT = 0.20
"""Trials whose markers were mis-tracked more than 20 % of the time are excluded (2.5)."""
SAMPLE_S = 0.5
"""Distance to path and speed are sampled every 500 ms (2.5)."""
TURN_WINDOW_S = 0.6
"""Induced turning angle: heading change over this window after an antenna stimulus (the
characterisation's window, beetle_sim.characterization)."""
ELYTRA_WINDOW_S = 0.5
"""Elytra speed gain: mean speed over this window after an elytra onset minus the same window
before it: Fig. 1F's "stimulation" against "stimulation-free" periods, read as the 0.5 s after
onset (the 200 ms train and the run it starts) against the 0.5 s before (the characterisation's
``speed_window_s``)."""


@dataclass(frozen=True)
class SweepConfig:
    beetles: int = 19
    trials: int = TRIALS_PER_BEETLE
    controller: str = "pcontroller"
    seed: int = 0
    population_seed: int = 0
    fixed_hz: float = 25.0
    lookahead_mm: float = LOOKAHEAD_MM
    steer_threshold_deg: float = STEER_THRESHOLD_DEG
    """|θ| above which the P-controller steers (the paper's 25°, 3.2); a sensitivity knob."""
    decision_clock: str = DEFAULT_DECISION_CLOCK
    """When the next decision comes (``beetle_sim.envs.task.DECISION_CLOCKS``)."""
    response_overrides: dict = field(default_factory=dict)
    """Model parameters changed from the profile's (``--set``, ``--vary``, a calibration draw):
    ResponseParams fields, or MocapParams fields for the capture (``profiles.split_overrides``)."""
    profile: str = DEFAULT_PROFILE
    """The beetle model (``beetle_sim.profiles``): ``s1``, ``prior`` or ``calibrated``."""
    backend: str = "physics"
    """The body: the MuJoCo hexapod, or the reduced planar kinematics (beetle_sim.reduced)."""
    policy: str = ""
    """A stable-baselines3 archive, for the ``policy`` controller (``beetle-sim evaluate``)."""
    policy_sha256: str = ""
    """Its content hash: a rerun with another file under the same name is refused."""

    def __post_init__(self) -> None:
        seeds = (0, 2**63 - 1)
        for name, low, high in (
            ("beetles", 1, 10_000),
            ("trials", 1, 1000),
            ("seed", *seeds),
            ("population_seed", *seeds),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                flag = name.replace("_", "-")
                raise ValueError(f"--{flag} must be an integer in [{low}, {high}], got {value!r}")
        from beetle_sim.beetle import BACKENDS
        from beetle_sim.controllers import CONTROLLERS

        if self.controller not in CONTROLLERS:
            raise ValueError(f"--controller must be one of {', '.join(CONTROLLERS)}, got {self.controller!r}")
        if self.backend not in BACKENDS:
            raise ValueError(f"--backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}")
        low, high = ANTENNA_FREQUENCY_RANGE_HZ
        if not low <= self.fixed_hz <= high:  # also refuses NaN
            raise ValueError(f"--fixed-hz must be in [{low:g}, {high:g}], got {self.fixed_hz}")
        if not 1.0 <= self.lookahead_mm <= 1000.0:  # also refuses NaN
            raise ValueError(f"--lookahead-mm must be in [1, 1000] mm, got {self.lookahead_mm}")
        if not 0.0 <= self.steer_threshold_deg <= 180.0:
            raise ValueError(f"--steer-threshold-deg must be in [0, 180] degrees, got {self.steer_threshold_deg}")
        if self.decision_clock not in DECISION_CLOCKS:
            clocks = ", ".join(DECISION_CLOCKS)
            raise ValueError(f"--decision-clock must be one of {clocks}, got {self.decision_clock!r}")
        if self.profile not in PROFILES:
            raise ValueError(f"--profile must be one of {', '.join(PROFILES)}, got {self.profile!r}")
        if (self.controller == "policy") != bool(self.policy):
            raise ValueError("a policy file goes with the 'policy' controller, and only with it (beetle-sim evaluate)")

    def to_dict(self) -> dict:
        return asdict(self)

    def digest(self) -> str:
        """What a record or bank line written under this configuration carries: the
        configuration, beetle-sim's version and source, the values of its profile and the model
        files the simulation loads, so that a run resumes only under the simulator that began it."""
        from beetle_sim import __version__

        profile = load_profile(self.profile)
        simulator = {"version": __version__, "source": source_sha256(), "model_files": simulation_files_sha256()}
        simulator["profile"] = {"overrides": profile.overrides, "capture": profile.capture}
        text = json.dumps({"config": self.to_dict(), **simulator}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class TrialSpec:
    beetle: int
    trial: int
    kp: float
    t_update: float
    reverse: bool
    seed: int


def design(config: SweepConfig) -> list[TrialSpec]:
    """Every trial of the experiment, beetle by beetle, in order."""
    total = config.beetles * config.trials
    pairs = np.tile(np.arange(len(PAIRS)), math.ceil(total / len(PAIRS)))[:total]
    np.random.default_rng([config.seed, 0x5EED]).shuffle(pairs)
    specs = []
    for b in range(config.beetles):
        for k in range(config.trials):
            kp, t_update = PAIRS[int(pairs[b * config.trials + k])]
            seed = int(np.random.SeedSequence([config.seed, b, k]).generate_state(1)[0])
            specs.append(TrialSpec(b, k, kp, t_update, reverse=bool(k % 2), seed=seed))
    return specs


def unilateral_run_positions(stimuli: list[dict]) -> list[int]:
    """Each stimulus's place in the run of consecutive stimuli on one antenna it belongs to
    (1: it starts one); 0 for an elytra stimulus, which ends any run."""
    positions, run, side = [], 0, None
    for s in stimuli:
        if s["kind"] == "antenna":
            run = run + 1 if s["side"] == side else 1
            side = s["side"]
        else:
            side, run = None, 0
        positions.append(run)
    return positions


def trial_metrics(info: dict, path) -> dict:
    """The per-trial measures of 2.5 and 3.3, from the filtered (motion-capture) trajectory."""
    traj = info["trajectory"]  # (n, 4): time, x, y, heading at 100 Hz
    t, xy, heading = traj[:, 0], traj[:, 1:3], np.unwrap(traj[:, 3])
    arc, lateral, _ = path.project(xy)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
    every = max(1, round(SAMPLE_S / dt))
    half = max(1, round(0.05 / dt))  # the speed's 100 ms window
    samples = np.arange(half, len(t) - half, every)
    speed = np.hypot(*(xy[samples + half] - xy[samples - half]).T) / (t[samples + half] - t[samples - half])
    stimuli = info["stimuli"]
    elytra = [s for s in stimuli if s["kind"] == "elytra"]
    onsets = {
        "antenna": [s["time_s"] for s in stimuli if s["kind"] == "antenna"],
        "elytra": [s["time_s"] for s in elytra],
    }
    angles = capture_turning_angles(t, heading, onsets["antenna"], TURN_WINDOW_S)
    gains = capture_speed_gains(t, xy, onsets["elytra"], ELYTRA_WINDOW_S)
    measured = speed_gain_onsets(t, onsets["elytra"], ELYTRA_WINDOW_S)
    positions = unilateral_run_positions(stimuli)
    run = max(positions, default=0)  # the longest run on one antenna
    lost = float(info["lost_frame_fraction"])
    exclusion = "unilateral" if run >= UNILATERAL_LIMIT else ("marker_loss" if lost > MARKER_LOSS_LIMIT else "")
    thin = traj[:: max(1, round(0.1 / dt))]
    return {
        "success": bool(info["success"]),
        "outcome": info["outcome"],
        "excluded": bool(exclusion),
        "exclusion": exclusion,
        "tracking_error_mm": path.area_of(arc, lateral) / path.length_mm,
        "navigation_time_s": float(info["navigation_time_s"]),
        "control_effort": len(stimuli),
        "distance_to_path_mm": np.abs(lateral[samples]).round(3).tolist(),
        "linear_speed_mm_s": speed.round(3).tolist(),
        "frequencies_hz": [s["frequency_hz"] for s in stimuli if s["kind"] == "antenna"],
        "turning_angles_deg": np.round(angles, 3).tolist(),
        "turn_sides": [s["side"] for s in stimuli if s["kind"] == "antenna"][: len(angles)],
        "turn_run_positions": [p for s, p in zip(stimuli, positions, strict=True) if s["kind"] == "antenna"][
            : len(angles)
        ],
        "turn_answers": [s["answer"] for s in stimuli if s["kind"] == "antenna"][: len(angles)],
        "elytra_stimuli": len(elytra),
        "elytra_gains_mm_s": np.round(gains, 3).tolist(),
        "elytra_answers": [s["answer"] for s, m in zip(elytra, measured, strict=True) if m],
        "longest_unilateral_run": run,
        "lost_frame_fraction": lost,
        "trajectory_xy": thin[:, 1:3].round(1).tolist(),
    }


class TrialBatch:
    """Trials of up to ``slots`` beetles stepped together through one ``SinePathTask``.

    Each slot runs one beetle's trials in order (its session carried from trial to trial, as
    the protocol has it), then takes the next beetle waiting. On the physics backend the slots'
    bodies step together on ``threads`` cores (``BatchedPhysicsEnv``'s body); every row's numbers
    are its own, so a trial's record is the same whichever slot and batch ran it
    (``tests/test_sweep.py``). ``slots = 1`` is one trial at a time (``beetle-sim run``).
    """

    def __init__(self, config: SweepConfig, slots: int = 1, threads: int | None = None):
        from beetle_sim.envs.sine_path import make_task
        from beetle_sim.profiles import model_params

        self.config = config
        self._policy = None
        # The hand-written controllers act in the continuous space; a policy in its own.
        action_type = self._load_policy().action_type if config.controller == "policy" else "continuous"
        params, capture = model_params(config.profile, config.response_overrides)
        self.task = make_task(
            slots, config.backend, config.population_seed, params, record=True, threads=threads,
            action_type=action_type, decision_clock=config.decision_clock, mocap=capture,
        )  # fmt: skip
        self.slots = slots
        self._digest = config.digest()  # every record carries it; computed once per batch

    def path(self, spec: TrialSpec):
        return self.task.paths[int(spec.reverse)]

    def _load_policy(self):
        """The policy of a ``policy`` sweep, loaded once per batch."""
        if self._policy is None:
            from beetle_sim.controllers.policy import PolicyController

            self._policy = PolicyController(self.config.policy, expected_sha256=self.config.policy_sha256)
        return self._policy

    def _controller(self, spec: TrialSpec, path):
        """The configured controller for one trial (a policy is loaded once per batch)."""
        from beetle_sim.controllers import make_controller

        if self.config.controller == "policy":
            return self._load_policy()
        return make_controller(self.config.controller, path, kp=spec.kp, seed=spec.seed, **self._controller_kwargs())

    def records(self, work) -> Iterator[dict]:
        """Run ``work``: (specs, session) per beetle, its remaining trials in order and its
        session after the trial before them (None: a new session). Each finished trial's
        record is yielded at once."""
        from collections import deque

        waiting = deque((deque(specs), session) for specs, session in work if specs)
        queues: list[deque] = [deque() for _ in range(self.slots)]
        sessions: list[dict | None] = [None] * self.slots
        running: list[TrialSpec | None] = [None] * self.slots
        controllers: list = [None] * self.slots
        started = np.zeros(self.slots)
        obs = np.zeros((self.slots, *self.task.spec.observation_space.shape), dtype=np.float32)

        def start(k: int) -> None:
            if not queues[k] and waiting:
                queues[k], sessions[k] = waiting.popleft()
            if not queues[k]:
                running[k] = None
                return
            spec = running[k] = queues[k].popleft()
            options = {"beetle_id": spec.beetle, "t_update": spec.t_update, "reverse": spec.reverse}
            options["new_session"] = True
            if sessions[k] is not None:
                options.update(session=sessions[k], rest_s=REST_S)
            obs[k], _ = self.task.reset(k, spec.seed, options)
            controllers[k] = self._controller(spec, self.path(spec))
            controllers[k].reset()
            started[k] = time.perf_counter()

        for k in range(self.slots):
            start(k)
        # On the physics, two halves of the slots in turn: one half's bodies step on the physics
        # threads while this thread observes, rewards and decides for the other. The reduced
        # body computes its motion at once, so there every slot steps in one call: half the
        # calls, each over twice the rows. Each row's numbers are its own, so the grouping
        # changes no result beyond the last bit of the vectorised maths (tests/test_sweep.py),
        # only the waiting.
        groups = 2 if self.config.backend == "physics" else 1
        members = [np.arange(h, self.slots, groups) for h in range(groups)]
        pending: list = [None] * groups
        while True:
            for h in range(groups):
                if pending[h] is not None:
                    rows = pending[h].rows
                    new_obs, _, terminated, truncated, infos = self.task.finish_step(pending[h])
                    obs[rows] = new_obs
                    for j in np.flatnonzero(terminated | truncated):
                        k = int(rows[j])
                        record = self._record(running[k], infos[j], k, time.perf_counter() - started[k])
                        sessions[k] = record["session_after"]
                        yield record
                        start(k)
                rows = np.array([k for k in members[h] if running[k] is not None], dtype=int)
                pending[h] = self.task.start_step(rows, self._act(controllers, obs, rows)) if len(rows) else None
            if all(p is None for p in pending):
                break

    def _act(self, controllers: list, obs: np.ndarray, rows: np.ndarray) -> list:
        if self._policy is not None:  # one policy for every slot: one forward pass
            return self._policy.act_many(obs[rows])
        return act_many([controllers[k] for k in rows], obs[rows])

    def _record(self, spec: TrialSpec, info: dict, k: int, wall_s: float) -> dict:
        from beetle_sim import __version__

        return {
            **asdict(spec),
            **trial_metrics(info, self.path(spec)),
            "session_after": self.task.beetles.session.to_dict(k),
            "wall_s": wall_s,
            "config_digest": self._digest,
            "version": __version__,
        }

    def run_one(self, spec: TrialSpec, session: dict | None = None) -> dict:
        """One trial on slot 0; ``session`` is the beetle's state after its previous trial."""
        [record] = self.records([([spec], session)])
        return record

    def close(self) -> None:
        walker = getattr(self.task.beetles.body, "walker", None)
        if walker is not None:
            walker.close()

    def _controller_kwargs(self) -> dict:
        name = self.config.controller
        carrot = {"lookahead_mm": self.config.lookahead_mm, "threshold_deg": self.config.steer_threshold_deg}
        if name == "pcontroller":
            return carrot
        if name == "fixed":
            return {**carrot, "frequency_hz": self.config.fixed_hz}
        return {}
