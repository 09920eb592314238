"""The sine-path task's rules, once, over a batch of K trials: the one implementation behind
``SinePathEnv`` (K = 1), ``ProtocolEnv`` (K = 1 plus the protocol schedule) and the batched
vector envs (``beetle_sim.envs.batched``: K trials on the reduced or the physics backend).

One step of a trial delivers at most one stimulus, then lets ``t_update`` seconds of simulated
time pass after its train (2.4: the controller decides every t_update; ``DECISION_CLOCKS`` for
the reading, and the onset-to-onset one beside it). A trial ends when the beetle reaches
the destination circle (terminated, success), leaves the Styrofoam sheet (terminated, failure),
the physics goes unstable (terminated, flagged), or after ``max_time_s`` (truncated, failure).
Observations come from the motion-capture model only (``envs/mocap.py``); the true state is in
the infos. Per-trial choices the protocol varies (t_update, direction, beetle, session, rest)
are reset options; what stays fixed for a task is its frozen ``TaskSpec``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding

from beetle_sim.beetle import Beetles, check_backend
from beetle_sim.body import Arena
from beetle_sim.envs.mocap import MocapParams, MotionCapture
from beetle_sim.envs.path import Path
from beetle_sim.response import ANSWERS, MAX_REST_S, ResponseParams
from beetle_sim.stimuli import ANTENNA_FREQUENCY_RANGE_HZ, AntennaStimulus, ElytraStimulus
from beetle_sim.validation import check_count, check_range

GOAL_RADIUS_MM = 40.0
"""Origin and destination circles, 40 mm radius (2.4)."""
MAX_TIME_S = 300.0
MAX_TIME_RANGE_S = (1.0, 3600.0)
"""A trial ends after 5 minutes (2.4)."""
LOOKAHEAD_MM = 60.0
"""The controller's look-ahead along the path (protocol.md: the paper's temporal target)."""
T_UPDATES = (1.0, 1.5, 2.0)
"""The paper's decision intervals (2.4)."""
T_UPDATE_RANGE_S = (0.5, 60)
TRIALS_PER_BEETLE = 12
REST_S = 300.0
"""Rest after each trial (2.4)."""
DISCRETE_FREQUENCIES_HZ = (10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)
"""Antenna frequencies of the discrete action space, over the paper's 10-40 Hz."""
CONTINUOUS_DEADZONE = 0.1
"""|turn| below this stimulates no antenna in the continuous action space."""
UNILATERAL_LIMIT = 15
"""The paper excluded trials with this many consecutive stimuli on one antenna (2.5)."""
SPEED_WINDOW_S = 0.5
"""The observation's speed and turn rate: over the last 0.5 s of capture."""
REWARD_SAMPLE_HZ = 10
"""Distance to the path enters the reward at 10 Hz (the paper samples it every 500 ms)."""
DECISION_CLOCKS = ("after_train", "fixed")
"""When the next decision comes. ``after_train`` (the default): t_update after the stimulus
train ends, so a step lasts t_update plus the train it delivered (antenna 0.4 s, elytra 0.2 s),
the loop of a controller that waits out each train before it sleeps t_update. ``fixed``: every
t_update from onset to onset. The paper says only "every t_update" (2.4); Table S2's control
effort per decision interval, 0.71-0.74 / 0.76-0.80 / 0.81-0.83 at t_update 1.0 / 1.5 / 2.0
(literature.md), is what a 0.4 s train waited out gives, t / (t + 0.4) = 0.71 / 0.79 / 0.83,
and the fixed clock gives 1.00 (every decision stimulates)."""
DEFAULT_DECISION_CLOCK = "after_train"

OBSERVATION: tuple[tuple[str, str, float], ...] = (
    ("x", "mm, floor frame", 600.0),
    ("y", "mm, floor frame", 300.0),
    ("cos_heading", "-", 1.0),
    ("sin_heading", "-", 1.0),
    ("lateral_offset", "mm, + = left of the path", 100.0),
    ("heading_error", "rad, path tangent minus heading", math.pi),
    ("lookahead_distance", "mm, to the look-ahead point", 100.0),
    ("lookahead_bearing", "rad, + = look-ahead point to the left", math.pi),
    ("progress", "fraction of the path's length", 1.0),
    ("distance_to_goal", "mm", 1000.0),
    ("speed", "mm/s over the last 0.5 s", 50.0),
    ("turn_rate", "deg/s over the last 0.5 s", 180.0),
    ("time_since_stimulus", "s (capped at 10)", 5.0),
    ("last_none", "1 if the last step delivered no stimulus", 1.0),
    ("last_elytra", "1 if it was elytra", 1.0),
    ("last_left_antenna", "1 if it was the left antenna", 1.0),
    ("last_right_antenna", "1 if it was the right antenna", 1.0),
    ("last_frequency", "Hz of the last antenna stimulus (0 if none)", 40.0),
    ("unilateral_run", "consecutive stimuli on the last-stimulated antenna", float(UNILATERAL_LIMIT)),
)
"""Observation components in order: (name, unit, scale); the value is quantity / scale."""
OBS_INDEX = {name: k for k, (name, _, _) in enumerate(OBSERVATION)}
OBS_BOUND = 10.0
_SCALE = np.array([scale for _, _, scale in OBSERVATION])

OUTCOMES = ("reached", "left_floor", "timeout", "unstable")
"""How an episode ends (``info["outcome"]``): the destination, off the floor, ``max_time_s``, or the
physics went unstable."""
REWARD_TERMS = ("progress", "path_distance", "success", "left_floor", "stimulation", "unilateral")
NONE, ELYTRA, LEFT, RIGHT = 0, 1, 2, 3
"""Stimulus kinds of a step; LEFT/RIGHT - 2 is the antenna's side index."""
KIND_NAMES = ("none", "elytra", "left", "right")
_DISCRETE_KINDS = np.array(
    [NONE, ELYTRA] + [LEFT] * len(DISCRETE_FREQUENCIES_HZ) + [RIGHT] * len(DISCRETE_FREQUENCIES_HZ)
)
_DISCRETE_FREQUENCIES_HZ = np.array([0.0, 0.0, *DISCRETE_FREQUENCIES_HZ, *DISCRETE_FREQUENCIES_HZ])
"""Discrete action a: no stimulus, the elytra, then the left antenna and the right one at each
of ``DISCRETE_FREQUENCIES_HZ``."""
NO_STIMULUS = {"kind": "none", "side": "", "frequency_hz": 0.0, "response_deg_s": 0.0, "answer": ""}
"""A step's stimulus record when it delivered none (``answer``: ``response.ANSWERS``)."""
RESET_OPTIONS = ("beetle_id", "new_session", "rest_s", "session", "t_update", "reverse")


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the named reward terms; their sum is the reward."""

    progress: float = 10.0
    """Per full path length of progress along it."""
    path_distance: float = 0.1
    """Per second spent at a mean 100 mm from the path (a penalty)."""
    success: float = 10.0
    left_floor: float = 10.0
    """Penalty for leaving the sheet."""
    stimulation: float = 0.01
    """Cost per stimulus delivered."""
    unilateral: float = 10.0
    """Penalty, once, when the run on one antenna reaches UNILATERAL_LIMIT: the replication
    protocol excludes such a trial (2.5), so for the experiment it is lost like a failure."""

    def __post_init__(self) -> None:
        for name in REWARD_TERMS:
            check_range(f"RewardWeights.{name}", getattr(self, name), -1e6, 1e6)


@dataclass(frozen=True)
class TaskSpec:
    """What stays fixed for a task: action space, path, limits, rewards, capture."""

    action_type: str = "discrete"
    path_amplitude_mm: float = 170.0
    path_wavelength_mm: float = 850.0
    waypoints_mm: tuple[tuple[float, float], ...] | None = None
    """A path of one's own instead of the sine (it is swapped for the reversed trials)."""
    t_update: float = 1.0
    """Default decision interval (a reset option overrides it per trial)."""
    decision_clock: str = DEFAULT_DECISION_CLOCK
    """``DECISION_CLOCKS``: whether a step also lasts the train it delivered."""
    max_time_s: float = MAX_TIME_S
    goal_radius_mm: float = GOAL_RADIUS_MM
    lookahead_mm: float = LOOKAHEAD_MM
    start_heading_sd_deg: float = 20.0
    population_size: int = 1000
    reward_weights: RewardWeights = field(default_factory=RewardWeights)
    mocap: MocapParams = field(default_factory=MocapParams)

    def __post_init__(self) -> None:
        if self.action_type not in ("discrete", "continuous"):
            raise ValueError(f"action_type must be 'discrete' or 'continuous', got {self.action_type!r}")
        if self.decision_clock not in DECISION_CLOCKS:
            raise ValueError(f"decision_clock must be one of {', '.join(DECISION_CLOCKS)}, got {self.decision_clock!r}")
        check_range("t_update", self.t_update, *T_UPDATE_RANGE_S)
        for name, low, high in (
            ("max_time_s", *MAX_TIME_RANGE_S),
            ("goal_radius_mm", 1.0, 500.0),
            ("lookahead_mm", 1.0, 1000.0),
            ("start_heading_sd_deg", 0.0, 180.0),
            ("path_amplitude_mm", 0.0, 1000.0),
            ("path_wavelength_mm", 1.0, 10_000.0),
        ):
            check_range(name, getattr(self, name), low, high)
        check_count("population_size", self.population_size, 1, 10_000_000)
        if isinstance(self.reward_weights, dict):
            object.__setattr__(self, "reward_weights", RewardWeights(**self.reward_weights))
        if not isinstance(self.reward_weights, RewardWeights):
            raise ValueError(f"reward_weights must be RewardWeights or a dict, got {self.reward_weights!r}")
        if not isinstance(self.mocap, MocapParams):
            raise ValueError(f"mocap must be MocapParams, got {self.mocap!r}")
        if self.waypoints_mm is not None:
            points = Path(self.waypoints_mm, Arena()).points  # checks the shape and the floor
            object.__setattr__(self, "waypoints_mm", tuple(tuple(float(v) for v in p) for p in points))
        path, _ = self.paths(Arena())
        gap = float(np.hypot(*(path.destination_mm - path.origin_mm)))
        if gap <= self.goal_radius_mm:  # a trial would "succeed" where it starts
            raise ValueError(
                f"the path's destination is {gap:.1f} mm from its origin, within goal_radius_mm "
                f"{self.goal_radius_mm:g}: a trial would end at once (a shorter or closed path)"
            )

    def paths(self, arena: Arena) -> tuple[Path, Path]:
        """The path and its reverse (origin and destination swapped)."""
        if self.waypoints_mm is not None:
            path = Path(self.waypoints_mm, arena)
        else:
            path = Path.sine(self.path_amplitude_mm, self.path_wavelength_mm, arena)
        return path, path.reversed()

    @property
    def action_space(self) -> gym.spaces.Space:
        if self.action_type == "discrete":
            return gym.spaces.Discrete(2 + 2 * len(DISCRETE_FREQUENCIES_HZ))
        return gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    @property
    def observation_space(self) -> gym.spaces.Box:
        return gym.spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(len(OBSERVATION),), dtype=np.float32)


def _wrap(angle):
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


def decode_action(action_type: str, action) -> tuple[int, float]:
    """(kind, frequency) of one action, with a clear error for an invalid one."""
    kinds, frequencies = decode_actions(action_type, [action])
    return int(kinds[0]), float(frequencies[0])


def decode_actions(action_type: str, actions) -> tuple[np.ndarray, np.ndarray]:
    """(kinds, frequencies) of a batch of actions, one each, the first invalid one refused with
    a clear error; the continuous ones checked and decoded as one array."""
    if action_type == "discrete":
        index = np.array([_discrete_index(a) for a in actions], dtype=int)
        return _DISCRETE_KINDS[index], _DISCRETE_FREQUENCIES_HZ[index]
    if all(isinstance(a, np.ndarray) and a.shape == (2,) and a.dtype.kind == "f" for a in actions):
        values = np.array(actions, dtype=float).reshape(-1, 2)  # what the env's own actions are
        _check_continuous(values)
    else:
        values = np.array([_continuous_values(a) for a in actions]).reshape(-1, 2)  # each checked in turn
    turn, thrust = values[:, 0], values[:, 1]
    low, high = ANTENNA_FREQUENCY_RANGE_HZ
    steer = np.abs(turn) >= CONTINUOUS_DEADZONE
    frequency = low + (high - low) * (np.abs(turn) - CONTINUOUS_DEADZONE) / (1.0 - CONTINUOUS_DEADZONE)
    # A left turn (turn > 0) needs the right antenna (3.1).
    kinds = np.where(steer, np.where(turn > 0, RIGHT, LEFT), np.where(thrust > 0.0, ELYTRA, NONE))
    return kinds, np.where(steer, np.minimum(np.maximum(frequency, low), high), 0.0)


def _discrete_index(action) -> int:
    """One discrete action as an index in [0, n), or the error naming what is wrong with it."""
    n = len(_DISCRETE_KINDS)
    if isinstance(action, np.ndarray) and action.shape in ((), (1,)):
        action = action.reshape(()).item()
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
        raise ValueError(f"discrete action must be an integer in [0, {n - 1}], got {action!r}")
    a = int(action)
    if not 0 <= a < n:
        raise ValueError(f"discrete action must be in [0, {n - 1}], got {a}")
    return a


def _continuous_values(action) -> np.ndarray:
    """One continuous action as floats (2,), or the error naming what is wrong with it."""
    raw = np.asarray(action)
    if raw.dtype == bool or not (np.issubdtype(raw.dtype, np.integer) or np.issubdtype(raw.dtype, np.floating)):
        raise ValueError(f"continuous action must be real numbers (turn, thrust), got {action!r}")
    a = raw.astype(float)
    if a.shape != (2,):
        raise ValueError(f"continuous action must have shape (2,) = (turn, thrust), got shape {a.shape}")
    _check_continuous(a[None, :])
    return a


def _check_continuous(values: np.ndarray) -> None:
    """Refuse the first of continuous actions (m, 2) that is not finite or not in [-1, 1]^2."""
    finite = np.isfinite(values).all(axis=1)
    inside = ~np.any(np.abs(values) > 1.0 + 1e-6, axis=1)
    for j in np.flatnonzero(~(finite & inside)):
        if not finite[j]:
            raise ValueError(f"continuous action must be finite, got {values[j].tolist()}")
        raise ValueError(f"continuous action must be in [-1, 1]^2, got {values[j].tolist()}")


@functools.lru_cache(maxsize=4096)
def stimulus_of(kind: int, frequency_hz: float) -> AntennaStimulus | ElytraStimulus | None:
    """The stimulus of a decoded action (immutable, so made once per kind and frequency)."""
    if kind == NONE:
        return None
    if kind == ELYTRA:
        return ElytraStimulus()
    return AntennaStimulus("left" if kind == LEFT else "right", frequency_hz)


def check_reset_options(options: dict | None) -> dict:
    """The reset options, each checked; unknown ones refused by name."""
    options = dict(options or {})
    unknown = set(options) - set(RESET_OPTIONS)
    if unknown:
        raise ValueError(f"reset options must be among {', '.join(RESET_OPTIONS)}; got {sorted(unknown)}")
    if "beetle_id" in options:
        b = options["beetle_id"]
        if isinstance(b, (bool, np.bool_)) or not isinstance(b, (int, np.integer)) or not 0 <= b < 2**63:
            raise ValueError(f"options['beetle_id'] must be an integer >= 0, got {b!r}")
    for name in ("new_session", "reverse"):
        if name in options and not isinstance(options[name], (bool, np.bool_)):
            raise ValueError(f"options[{name!r}] must be a bool, got {options[name]!r}")
    if "rest_s" in options:
        rest = options["rest_s"]
        if isinstance(rest, (bool, np.bool_)) or not isinstance(rest, (int, float, np.integer, np.floating)):
            raise ValueError(f"options['rest_s'] must be a number of seconds in [0, {MAX_REST_S:g}], got {rest!r}")
        check_range("options['rest_s']", rest, 0.0, MAX_REST_S)
    if "t_update" in options:
        check_range("options['t_update']", options["t_update"], *T_UPDATE_RANGE_S)
    if "session" in options and not isinstance(options["session"], dict):
        raise ValueError(f"options['session'] must be a session record (dict), got {options['session']!r}")
    return options


class SinePathTask:
    """K sine-path trials stepped together: the task's state and rules (see the module).

    ``record`` keeps each trial's stimuli and trajectories for the episode summary (the metrics
    need them; RL training does not).
    """

    def __init__(
        self,
        spec: TaskSpec,
        num: int = 1,
        backend: str = "physics",
        population_seed: int = 0,
        params: ResponseParams | None = None,
        beetles: Beetles | None = None,
        record: bool = True,
    ):
        self.spec = spec
        self.num = check_count("num_envs", num, 1, 100_000)
        self.beetles = beetles or Beetles(num, check_backend(backend), population_seed, params)
        if self.beetles.num != self.num:
            raise ValueError(f"the beetles hold {self.beetles.num} rows, expected {self.num}")
        self.backend = self.beetles.backend
        self.record = record
        self.arena = Arena()
        self.paths = spec.paths(self.arena)
        mp = spec.mocap
        self.mocap = MotionCapture(mp, self.num)
        self.sample_every = max(1, round(1.0 / (mp.rate_hz * self.beetles.dt)))
        self.rate = mp.rate_hz
        self.np_random: list[np.random.Generator | None] = [None] * self.num
        z = np.zeros
        k = self.num
        self.t_update = np.full(k, spec.t_update)
        self.reverse = z(k, dtype=bool)
        self.time_s = z(k)
        self.last_kind, self.last_frequency = z(k, dtype=int), z(k)
        self.last_stimulus_s = np.full(k, -np.inf)
        self.run_side, self.run_count = np.full(k, -1), z(k, dtype=int)
        self.arc_mm = z(k)
        self.done = np.ones(k, dtype=bool)
        self.obs = z((k, len(OBSERVATION)), dtype=np.float32)
        self.carrot_mm = z((k, 2))
        self.stimuli: list[list[dict]] = [[] for _ in range(k)]
        self.filtered: list[list[np.ndarray]] = [[] for _ in range(k)]
        self.true: list[list[np.ndarray]] = [[] for _ in range(k)]

    def path(self, k: int) -> Path:
        return self.paths[int(self.reverse[k])]

    # ------------------------------------------------------------------ reset
    def reset(self, k: int, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start a new trial on row ``k`` (``seed`` reseeds the row's generator)."""
        obs, infos = self.reset_many([k], [seed], [options])
        return obs[0], infos[0]

    def reset_many(self, rows, seeds, options) -> tuple[np.ndarray, list[dict]]:
        """``reset`` of several rows at once (one seed and options dict each)."""
        rows = np.asarray(rows, dtype=int)
        spec, beetles = self.spec, self.beetles
        poses = np.empty((len(rows), 3))
        for j, (k, seed, opts) in enumerate(zip(rows, seeds, options, strict=True)):
            opts = check_reset_options(opts)
            if seed is not None or self.np_random[k] is None:
                self.np_random[k], _ = seeding.np_random(seed)
            rng = self.np_random[k]
            beetle_id = opts["beetle_id"] if "beetle_id" in opts else int(rng.integers(spec.population_size))
            # A fresh session unless asked to carry this beetle's attenuation on: reset(seed)
            # alone must not depend on what ran before.
            new_session = bool(opts.get("new_session", True))
            if new_session or beetle_id != int(beetles.cns.beetle_id[k]):
                beetles.select(k, int(beetle_id), new_session=True)
            if "session" in opts:
                beetles.session.load(k, opts["session"])
            self.t_update[k] = float(opts.get("t_update", spec.t_update))
            self.reverse[k] = bool(opts.get("reverse", False))
            path = self.path(k)
            start = path.origin_mm
            heading = float(path.heading_at(0.0)) + math.radians(spec.start_heading_sd_deg) * float(
                np.clip(rng.standard_normal(), -2.0, 2.0)
            )
            rest_s = float(opts.get("rest_s", 0.0))
            beetles.start_trial(k, seed=int(rng.integers(2**31)), xy_mm=start, heading_rad=heading, rest_s=rest_s)
            self.mocap.start(k, np.random.default_rng(int(rng.integers(2**31))))
            poses[j] = start[0], start[1], heading
        self.time_s[rows], self.last_kind[rows], self.last_frequency[rows] = 0.0, NONE, 0.0
        self.last_stimulus_s[rows], self.run_side[rows], self.run_count[rows], self.arc_mm[rows] = -np.inf, -1, 0, 0.0
        self.done[rows] = False
        first = self.mocap.observe(rows, poses[:, None, :], np.ones(len(rows), dtype=int))
        self.obs[rows] = self._observe(rows, first[:, 0], np.zeros(len(rows)), np.zeros(len(rows)))
        infos = []
        for j, k in enumerate(rows):
            self.stimuli[k] = []
            self.filtered[k] = [np.c_[[0.0], self.mocap.analysed[j]]] if self.record else []
            self.true[k] = [np.c_[[0.0], poses[j : j + 1]]] if self.record else []
            pose = tuple(float(v) for v in poses[j])
            infos.append(self._info(k, pose, (0.0, 0.0), None, dict.fromkeys(REWARD_TERMS, 0.0), False))
        return self.obs[rows].copy(), infos

    # ------------------------------------------------------------ observation
    def _project(self, rows: np.ndarray, xy: np.ndarray):
        """Project (m, ..., 2) points of rows onto each row's own path."""
        arc, lateral, tangent = (np.empty(xy.shape[:-1]) for _ in range(3))
        for r, path in enumerate(self.paths):
            sel = self.reverse[rows] == bool(r)
            if sel.any():
                arc[sel], lateral[sel], tangent[sel] = path.project(xy[sel])
        return arc, lateral, tangent

    def _observe(
        self, rows: np.ndarray, pose: np.ndarray, speed: np.ndarray, turn_rate: np.ndarray, projected=None
    ) -> np.ndarray:
        """Observations of rows at their filtered poses (m, 3), at their trials' current time
        (``projected``: the poses' projection onto the path, when the caller has it)."""
        x, y, heading = pose[:, 0], pose[:, 1], pose[:, 2]
        arc, lateral, tangent = projected if projected is not None else self._project(rows, pose[:, :2])
        ahead, goal = np.empty((len(rows), 2)), np.empty((len(rows), 2))
        for r, path in enumerate(self.paths):
            sel = self.reverse[rows] == bool(r)
            if sel.any():
                ahead[sel] = path.point_at(arc[sel] + self.spec.lookahead_mm)
                goal[sel] = path.destination_mm
        self.carrot_mm[rows] = ahead
        dx, dy = ahead[:, 0] - x, ahead[:, 1] - y
        kinds = self.last_kind[rows]
        values = np.stack(
            [
                x,
                y,
                np.cos(heading),
                np.sin(heading),
                lateral,
                _wrap(tangent - heading),
                np.hypot(dx, dy),
                _wrap(np.arctan2(dy, dx) - heading),
                arc / self.paths[0].length_mm,
                np.hypot(goal[:, 0] - x, goal[:, 1] - y),
                speed,
                turn_rate,
                np.minimum(self.time_s[rows] - self.last_stimulus_s[rows], 10.0),
                kinds == NONE,
                kinds == ELYTRA,
                kinds == LEFT,
                kinds == RIGHT,
                self.last_frequency[rows],
                self.run_count[rows],
            ],
            axis=1,
        )
        return np.clip(values / _SCALE, -OBS_BOUND, OBS_BOUND).astype(np.float32)

    # ------------------------------------------------------------------- step
    def step(self, rows, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        """One decision on each of ``rows`` (one action each): observations, rewards,
        terminated, truncated and infos, one per row."""
        return self.finish_step(self.start_step(rows, actions))

    def start_step(self, rows, actions) -> _Pending:
        """The first half of ``step``: the stimuli delivered and the bodies set walking. Until
        ``finish_step`` of what it returns, other rows may be stepped, finished or reset (the
        physics bodies of these rows step meanwhile on the body's threads)."""
        rows = np.asarray(rows, dtype=int)
        if len(actions) != len(rows):
            raise ValueError(f"expected {len(rows)} actions, one per env, got {len(actions)}")
        if np.any(self.done[rows]):
            raise RuntimeError("step() called on a finished episode: call reset() first")
        kind, freq = decode_actions(self.spec.action_type, actions)
        stimulated = kind != NONE
        train_s = np.zeros(len(rows))
        records = [{"time_s": float(self.time_s[k]), **NO_STIMULUS} for k in rows]
        if stimulated.any():
            hit = np.flatnonzero(stimulated)
            stimuli = [stimulus_of(int(kind[j]), float(freq[j])) for j in hit]
            yaw, _ = self.beetles.stimulate(rows[hit], stimuli)
            answers = self.beetles.cns.last_answer[rows[hit]]
            for j, stimulus, amp, answer in zip(hit, stimuli, yaw, answers, strict=True):
                antenna = isinstance(stimulus, AntennaStimulus)
                records[j].update(
                    kind=stimulus.kind,
                    side=stimulus.side.value if antenna else "",
                    frequency_hz=stimulus.frequency_hz,
                    response_deg_s=float(amp),
                    answer=ANSWERS[answer],
                )
                self.stimuli[rows[j]].append(records[j])
                train_s[j] = stimulus.duration_s
        antenna = kind >= LEFT
        self.last_kind[rows] = kind
        self.last_frequency[rows] = np.where(antenna, freq, 0.0)
        self.last_stimulus_s[rows] = np.where(stimulated, self.time_s[rows], self.last_stimulus_s[rows])
        side = np.where(antenna, kind - LEFT, -1)
        run = np.where(side == self.run_side[rows], self.run_count[rows] + 1, 1)
        self.run_count[rows] = np.where(stimulated, np.where(antenna, run, 0), self.run_count[rows])
        self.run_side[rows] = np.where(stimulated, side, self.run_side[rows])

        wait = self.t_update[rows] + (train_s if self.spec.decision_clock == "after_train" else 0.0)
        steps = self.beetles.steps_for(wait)
        self.done[rows] = True  # in flight: not to be stepped again before finish_step
        return _Pending(rows, stimulated, records, steps, self.beetles.start_advance(rows, steps))

    def finish_step(self, pending: _Pending):
        """The second half of ``step``: wait for the bodies, then observe, end and reward."""
        rows, stimulated, records, steps = pending.rows, pending.stimulated, pending.records, pending.steps
        motion, _, _ = pending.finish()
        every = self.sample_every
        frames = steps // every
        n = int(frames.max())
        m = len(rows)
        cols = np.arange(n)[None, :]
        valid = cols < frames[:, None]
        # Every ``every``-th body step is a capture frame; past a row's own steps the body's
        # samples repeat its last pose, so a plain strided slice is each row's frames.
        true = np.stack(
            [v[:, every - 1 :: every][:, :n] for v in (motion.x_mm, motion.y_mm, motion.heading_rad)], axis=-1
        )
        times = self.time_s[rows, None] + (cols + 1) / self.rate
        finite = np.all(np.isfinite(true) | ~valid[..., None], axis=(1, 2))
        unstable = motion.unstable | ~finite
        filtered = self.mocap.observe(rows, np.nan_to_num(true), frames)
        analysed = self.mocap.analysed  # the recorded trajectory: the offline analysis's poses

        # The first ending event inside this step cuts it short; on a tie the order reached,
        # left_floor, timeout decides.
        half_x, half_y = self.arena.length_mm / 2, self.arena.width_mm / 2
        off = (np.abs(true[..., 0]) > half_x) | (np.abs(true[..., 1]) > half_y)
        goal = np.where(self.reverse[rows, None], self.paths[1].destination_mm, self.paths[0].destination_mm)
        reached = np.hypot(filtered[..., 0] - goal[:, None, 0], filtered[..., 1] - goal[:, None, 1])
        reached = reached <= self.spec.goal_radius_mm
        timeout = times >= self.spec.max_time_s - 1e-9
        first = np.full((3, m), n + 1)
        for e, hits in enumerate((reached, off, timeout)):
            hits = hits & valid
            first[e] = np.where(hits.any(axis=1), hits.argmax(axis=1), n + 1)
        earliest = first.min(axis=0)
        ended = (earliest <= n) & ~unstable
        outcome = np.where(unstable, 3, np.where(ended, np.argmax(first == earliest, axis=0), -1))
        end = np.where(ended, earliest + 1, frames)
        last = np.arange(m), end - 1
        self.time_s[rows] = times[last]

        # Speed and turn rate over the step's last 0.5 s of capture.
        span = np.minimum(end, round(SPEED_WINDOW_S * self.rate) + 1)
        tail, head = filtered[last], filtered[np.arange(m), end - span]
        seconds = np.maximum((span - 1) / self.rate, 1e-9)
        moving = span > 1
        speed = np.where(moving, np.hypot(tail[:, 0] - head[:, 0], tail[:, 1] - head[:, 1]) / seconds, 0.0)
        turn_rate = np.where(moving, np.degrees(_wrap(tail[:, 2] - head[:, 2])) / seconds, 0.0)
        # Distance to the path at 10 Hz, and progress at the step's end. The last sample is the
        # step's last frame, so its projection is also the observation's.
        every_sample = round(self.rate / REWARD_SAMPLE_HZ)
        sample = (end[:, None] - 1) % every_sample + every_sample * np.arange(n // every_sample + 1)[None, :]
        in_step = sample < end[:, None]
        points = filtered[np.arange(m)[:, None], np.minimum(sample, n - 1), :2]
        arc, lateral, tangent = self._project(rows, points)
        # A running sum read at each row's last sample: the same additions whatever the padding.
        count = in_step.sum(axis=1)
        mean_lateral = np.cumsum(np.abs(lateral) * in_step, axis=1)[np.arange(m), count - 1] / count
        at_end = np.arange(m), (end - 1) // every_sample
        new_arc = arc[at_end]

        obs = self._observe(rows, tail, speed, turn_rate, (new_arc, lateral[at_end], tangent[at_end]))
        obs = np.where(unstable[:, None], self.obs[rows], obs)  # never NaN: keep the last valid observation
        terms = reward_terms(
            self.spec.reward_weights,
            progress_mm=new_arc - self.arc_mm[rows],
            path_length_mm=self.paths[0].length_mm,
            mean_lateral_mm=mean_lateral,
            seconds=end / self.rate,
            outcome=outcome,
            stimulated=stimulated,
            run_count=self.run_count[rows],
        )
        reward = sum(terms.values())
        self.arc_mm[rows] = new_arc
        self.obs[rows] = obs
        terminated = (outcome == 0) | (outcome == 1) | (outcome == 3)
        truncated = outcome == 2
        self.done[rows] = terminated | truncated

        # The infos' numbers as Python scalars, converted once for all rows.
        lost = self.mocap.lost_frame_fraction(rows).tolist()
        poses, drives = true[last].tolist(), motion.drive.tolist()
        columns = [v.tolist() for v in terms.values()]
        term_values = [dict(zip(terms, values, strict=True)) for values in zip(*columns, strict=True)]
        flags = unstable.tolist()
        infos = []
        for j, k in enumerate(rows):
            if self.record:
                e = int(end[j])
                self.true[k].append(np.column_stack((times[j, :e], true[j, :e])))
                self.filtered[k].append(np.column_stack((times[j, :e], analysed[j, :e])))
            info = self._info(k, tuple(poses[j]), tuple(drives[j]), records[j], term_values[j], flags[j], lost[j])
            if self.done[k]:
                info.update(self.episode_summary(k, OUTCOMES[outcome[j]]))
            infos.append(info)
        return obs, reward, terminated, truncated, infos

    def _info(self, k: int, true_pose, drive, stimulus, terms, unstable, lost=None) -> dict:
        if stimulus is None:
            stimulus = {"time_s": 0.0, **NO_STIMULUS}
        return {
            "time_s": float(self.time_s[k]),
            "beetle_id": int(self.beetles.cns.beetle_id[k]),
            "t_update": float(self.t_update[k]),
            "true_pose": true_pose,
            "drive": drive,
            "stimulus": stimulus,
            "reward_terms": terms,
            "lost_frame_fraction": float(self.mocap.lost_frame_fraction([k])[0]) if lost is None else lost,
            "unstable": unstable,
            **({"session": self.beetles.session.to_dict(k)} if self.record else {}),
        }

    def episode_summary(self, k: int, outcome: str) -> dict:
        """What the metrics need at the end of an episode."""
        summary = {"success": outcome == "reached", "outcome": outcome, "navigation_time_s": float(self.time_s[k])}
        if self.record:
            summary.update(
                stimuli=list(self.stimuli[k]),
                trajectory=np.concatenate(self.filtered[k]),
                true_trajectory=np.concatenate(self.true[k]),
            )
        return summary


@dataclass(frozen=True)
class _Pending:
    """A step between ``start_step`` and ``finish_step``."""

    rows: np.ndarray
    stimulated: np.ndarray
    records: list
    steps: np.ndarray
    finish: object


def reward_terms(
    weights: RewardWeights,
    progress_mm,
    path_length_mm: float,
    mean_lateral_mm,
    seconds,
    outcome,
    stimulated,
    run_count,
) -> dict[str, np.ndarray]:
    """The named reward terms of a step, arrays over the rows; the reward is their sum."""
    w = weights
    zero = np.zeros(np.shape(progress_mm))
    return {
        "progress": w.progress * np.asarray(progress_mm) / path_length_mm,
        "path_distance": -w.path_distance * np.asarray(mean_lateral_mm) / 100.0 * np.asarray(seconds),
        "success": np.where(outcome == 0, w.success, zero),
        "left_floor": np.where(outcome == 1, -w.left_floor, zero),
        "stimulation": np.where(stimulated, -w.stimulation, zero),
        "unilateral": np.where(stimulated & (run_count == UNILATERAL_LIMIT), -w.unilateral, zero),
    }


@dataclass
class ProtocolSchedule:
    """The replication protocol's order of trials, as reset options (2.4).

    Each beetle runs ``trials_per_beetle`` trials in a row with its session carried on and a rest
    before each later trial; the decision interval is drawn from ``t_updates`` each trial and
    origin and destination swap between consecutive trials. Then the next beetle, drawn from
    the population.
    """

    t_updates: tuple[float, ...] = T_UPDATES
    trials_per_beetle: int = TRIALS_PER_BEETLE
    rest_s: float = REST_S
    population_size: int = 1000
    trial: int = 0
    beetle_id: int = 0

    def __post_init__(self) -> None:
        self.t_updates = tuple(float(t) for t in np.atleast_1d(self.t_updates))
        if not self.t_updates:
            raise ValueError("t_updates must hold at least one decision interval")
        for t in self.t_updates:
            check_range("t_updates", t, *T_UPDATE_RANGE_S)
        check_count("trials_per_beetle", self.trials_per_beetle, 1, 100_000)
        self.rest_s = check_range("rest_s", self.rest_s, 0.0, MAX_REST_S)
        check_count("population_size", self.population_size, 1, 10_000_000)

    def next_trial(self, rng: np.random.Generator) -> tuple[int, dict]:
        """The next trial's seed and reset options, drawn from ``rng``."""
        index = self.trial % self.trials_per_beetle  # this beetle's trial, as in the protocol's design
        first = index == 0
        if first:
            self.beetle_id = int(rng.integers(self.population_size))
        t_update = self.t_updates[int(rng.integers(len(self.t_updates)))]
        self.trial += 1
        options = {
            "beetle_id": self.beetle_id,
            "new_session": first,
            "rest_s": 0.0 if first else self.rest_s,
            "t_update": t_update,
            "reverse": bool(index % 2),
        }
        return int(rng.integers(2**31)), options
