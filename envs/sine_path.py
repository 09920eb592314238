"""``BeetleSim/SinePath-v0``: steer a stimulated beetle along the paper's sine path.

One ``step`` delivers at most one stimulus, then lets ``t_update`` seconds of simulated time pass
(2.4: the controller decides every t_update). The episode ends when the beetle reaches the
destination circle (terminated, success), leaves the Styrofoam sheet (terminated, failure), the
physics goes unstable (terminated, flagged), or after ``max_time_s`` (truncated, failure).

Observations come from the motion-capture model only (``envs/mocap.py``); the true state is in
``info``. See ``OBSERVATION`` for each component, its unit and scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import gymnasium as gym
import numpy as np

from beetle_sim.beetle import BACKENDS, Beetle, make_beetle
from beetle_sim.body import Arena
from beetle_sim.envs.mocap import MocapParams, MotionCapture
from beetle_sim.envs.path import Path
from beetle_sim.stimuli import ANTENNA_FREQUENCY_RANGE_HZ, AntennaStimulus, ElytraStimulus
from beetle_sim.validation import check_range

GOAL_RADIUS_MM = 40.0
"""Origin and destination circles, 40 mm radius (2.4)."""
MAX_TIME_S = 300.0
"""A trial ends after 5 minutes (2.4)."""
DISCRETE_FREQUENCIES_HZ = (10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)
"""Antenna frequencies of the discrete action space, over the paper's 10-40 Hz."""
CONTINUOUS_DEADZONE = 0.1
"""|turn| below this stimulates no antenna in the continuous action space."""
UNILATERAL_LIMIT = 15
"""The paper excluded trials with this many consecutive stimuli on one antenna (2.5)."""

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


OUTCOMES = ("reached", "left_floor", "timeout", "unstable")
"""How an episode ends (``info["outcome"]``): the destination, off the floor, ``max_time_s``, or the physics
went unstable."""

REWARD_TERMS = ("progress", "path_distance", "success", "left_floor", "stimulation", "unilateral")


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


def _wrap(angle):
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


@dataclass
class _Trial:
    """Bookkeeping of one episode."""

    time_s: float = 0.0
    stimuli: list[dict] = field(default_factory=list)
    filtered: list[np.ndarray] = field(default_factory=list)
    true: list[np.ndarray] = field(default_factory=list)
    last_kind: str = "none"
    last_frequency_hz: float = 0.0
    last_stimulus_s: float = -math.inf
    run_side: str = ""
    run_count: int = 0
    """Consecutive stimuli on antenna ``run_side``, counted as the exclusion rule counts them."""
    arc_mm: float = 0.0
    done: bool = False


class SinePathEnv(gym.Env):
    """The paper's navigation task on one simulated beetle at a time (physics backend)."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        t_update: float = 1.0,
        action_type: str = "discrete",
        path_amplitude_mm: float = 170.0,
        path_wavelength_mm: float = 850.0,
        waypoints_mm=None,
        reverse: bool = False,
        max_time_s: float = MAX_TIME_S,
        goal_radius_mm: float = GOAL_RADIUS_MM,
        lookahead_mm: float = 60.0,
        start_heading_sd_deg: float = 20.0,
        population_seed: int = 0,
        population_size: int = 1000,
        reward_weights: RewardWeights | dict | None = None,
        mocap: MocapParams | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 640),
        backend: str = "physics",
        beetle: Beetle | None = None,
    ):
        check_range("t_update", t_update, 0.5, 60)
        if action_type not in ("discrete", "continuous"):
            raise ValueError(f"action_type must be 'discrete' or 'continuous', got {action_type!r}")
        if backend not in BACKENDS:
            raise ValueError(f"backend must be 'physics' or 'reduced', got {backend!r}")
        if backend == "reduced" and render_mode is not None:
            raise ValueError("render_mode needs the physics backend (the reduced one has no body to draw)")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        for name, value, low, high in (
            ("max_time_s", max_time_s, 1.0, 3600.0),
            ("goal_radius_mm", goal_radius_mm, 1.0, 500.0),
            ("lookahead_mm", lookahead_mm, 1.0, 1000.0),
            ("start_heading_sd_deg", start_heading_sd_deg, 0.0, 180.0),
        ):
            check_range(name, value, low, high)
        if isinstance(population_size, bool) or not isinstance(population_size, int) or population_size < 1:
            raise ValueError(f"population_size must be an integer >= 1, got {population_size!r}")

        self.arena = Arena()
        if waypoints_mm is not None:
            path = Path(waypoints_mm, self.arena)
        else:
            path = Path.sine(path_amplitude_mm, path_wavelength_mm, self.arena)
        self.path = path.reversed() if reverse else path
        self.t_update = float(t_update)
        self.action_type = action_type
        self.max_time_s = float(max_time_s)
        self.goal_radius_mm = float(goal_radius_mm)
        self.lookahead_mm = float(lookahead_mm)
        self.start_heading_sd_deg = float(start_heading_sd_deg)
        self.population_size = population_size
        if isinstance(reward_weights, dict):
            reward_weights = RewardWeights(**reward_weights)
        self.weights = reward_weights or RewardWeights()
        self.mocap_params = mocap or MocapParams()
        self.render_mode = render_mode
        self.render_size = render_size
        self.backend = backend
        self.beetle = beetle or make_beetle(backend, population_seed)
        self._sample_every = max(1, round(1.0 / (self.mocap_params.rate_hz * self.beetle.walker.dt)))

        if action_type == "discrete":
            self.action_space = gym.spaces.Discrete(2 + 2 * len(DISCRETE_FREQUENCIES_HZ))
        else:
            self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(len(OBSERVATION),), dtype=np.float32)
        self._scale = np.array([scale for _, _, scale in OBSERVATION])
        self._renderer = None
        self.carrot_mm: np.ndarray | None = None
        self._trial = _Trial(done=True)
        self._obs = np.zeros(len(OBSERVATION), dtype=np.float32)

    # ----------------------------------------------------------------- actions
    def decode_action(self, action) -> AntennaStimulus | ElytraStimulus | None:
        """The stimulus an action delivers (or None), with a clear error for invalid actions."""
        if self.action_type == "discrete":
            if isinstance(action, np.ndarray) and action.shape in ((), (1,)):
                action = action.reshape(()).item()
            if isinstance(action, bool) or not isinstance(action, (int, np.integer)):
                raise ValueError(
                    f"discrete action must be an integer in [0, {self.action_space.n - 1}], got {action!r}"
                )
            a = int(action)
            if not 0 <= a < self.action_space.n:
                raise ValueError(f"discrete action must be in [0, {self.action_space.n - 1}], got {a}")
            if a == 0:
                return None
            if a == 1:
                return ElytraStimulus()
            k = a - 2
            n = len(DISCRETE_FREQUENCIES_HZ)
            return AntennaStimulus("left" if k < n else "right", DISCRETE_FREQUENCIES_HZ[k % n])
        a = np.asarray(action, dtype=float)
        if a.shape != (2,):
            raise ValueError(f"continuous action must have shape (2,) = (turn, thrust), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"continuous action must be finite, got {a.tolist()}")
        if np.any(np.abs(a) > 1.0 + 1e-6):
            raise ValueError(f"continuous action must be in [-1, 1]^2, got {a.tolist()}")
        turn, thrust = float(a[0]), float(a[1])
        if abs(turn) >= CONTINUOUS_DEADZONE:
            low, high = ANTENNA_FREQUENCY_RANGE_HZ
            frequency = low + (high - low) * (abs(turn) - CONTINUOUS_DEADZONE) / (1.0 - CONTINUOUS_DEADZONE)
            # A left turn (turn > 0) needs the right antenna (3.1).
            return AntennaStimulus("right" if turn > 0 else "left", min(max(frequency, low), high))
        return ElytraStimulus() if thrust > 0.0 else None

    # ------------------------------------------------------------ observation
    def _observe(self, filtered: np.ndarray) -> np.ndarray:
        """Observation from the filtered capture samples of the last step (n, 3)."""
        x, y, heading = filtered[-1]
        arc, lateral, tangent = self.path.project(np.array([x, y]))
        arc = float(arc)
        ahead = self.path.point_at(arc + self.lookahead_mm)
        dx, dy = ahead[0] - x, ahead[1] - y
        bearing = float(_wrap(math.atan2(dy, dx) - heading))
        goal = self.path.destination_mm
        span = min(len(filtered), round(0.5 * self.mocap_params.rate_hz) + 1)
        recent = filtered[-span:]
        seconds = max((span - 1) / self.mocap_params.rate_hz, 1e-9)
        speed = math.hypot(recent[-1, 0] - recent[0, 0], recent[-1, 1] - recent[0, 1]) / seconds if span > 1 else 0.0
        turn_rate = math.degrees(float(_wrap(recent[-1, 2] - recent[0, 2]))) / seconds if span > 1 else 0.0
        t = self._trial
        kinds = [t.last_kind == k for k in ("none", "elytra", "left", "right")]
        values = np.array(
            [
                x,
                y,
                math.cos(heading),
                math.sin(heading),
                float(lateral),
                float(_wrap(float(tangent) - heading)),
                math.hypot(dx, dy),
                bearing,
                arc / self.path.length_mm,
                math.hypot(goal[0] - x, goal[1] - y),
                speed,
                turn_rate,
                min(t.time_s - t.last_stimulus_s, 10.0),
                *kinds,
                t.last_frequency_hz,
                t.run_count,
            ]
        )
        self.carrot_mm = ahead
        return np.clip(values / self._scale, -OBS_BOUND, OBS_BOUND).astype(np.float32)

    # ------------------------------------------------------------------- API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"beetle_id", "new_session", "rest_s"}
        if unknown:
            raise ValueError(f"reset options must be among beetle_id, new_session, rest_s; got {sorted(unknown)}")
        rng = self.np_random
        if "beetle_id" in options:
            beetle_id = options["beetle_id"]
            if isinstance(beetle_id, bool) or not isinstance(beetle_id, (int, np.integer)) or beetle_id < 0:
                raise ValueError(f"options['beetle_id'] must be an integer >= 0, got {beetle_id!r}")
        else:
            beetle_id = int(rng.integers(self.population_size))
        # A fresh session unless asked to carry this beetle's attenuation on: reset(seed) alone
        # must not depend on what ran before.
        new_session = options.get("new_session", True)
        if not isinstance(new_session, (bool, np.bool_)):
            raise ValueError(f"options['new_session'] must be a bool, got {new_session!r}")
        rest_s = options.get("rest_s", 0.0)
        if isinstance(rest_s, bool) or not isinstance(rest_s, (int, float)) or not 0 <= rest_s < math.inf:
            raise ValueError(f"options['rest_s'] must be a number of seconds >= 0, got {rest_s!r}")
        if new_session or beetle_id != self.beetle.beetle_id:
            self.beetle.select(int(beetle_id), new_session=True)

        start = self.path.origin_mm
        heading = float(self.path.heading_at(0.0)) + math.radians(self.start_heading_sd_deg) * float(
            np.clip(rng.standard_normal(), -2.0, 2.0)
        )
        self.beetle.start_trial(seed=int(rng.integers(2**31)), xy_mm=start, heading_rad=heading, rest_s=float(rest_s))
        self.mocap = MotionCapture(self.mocap_params, np.random.default_rng(int(rng.integers(2**31))))
        self._trial = _Trial()
        first = self.mocap.observe(np.array([start[0]]), np.array([start[1]]), np.array([heading]))
        self._trial.filtered.append(np.c_[[0.0], first])
        self._trial.true.append(np.array([[0.0, start[0], start[1], heading]]))
        self._obs = self._observe(first)
        return self._obs, self._info(true_pose=(start[0], start[1], heading), drive=(0.0, 0.0))

    def step(self, action):
        t = self._trial
        if t.done:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        stimulus = self.decode_action(action)
        # Always a dict (kind "none" when nothing is delivered): vector envs merge infos by type.
        record = {"time_s": t.time_s, "kind": "none", "side": "", "frequency_hz": 0.0, "response_deg_s": 0.0}
        if stimulus is not None:
            event = self.beetle.stimulate(stimulus)
            record.update(
                kind=stimulus.kind,
                side=stimulus.side.value if isinstance(stimulus, AntennaStimulus) else "",
                frequency_hz=stimulus.frequency_hz,
                response_deg_s=event.yaw_amplitude_deg_s,
            )
            t.stimuli.append(record)
            t.last_kind = stimulus.side.value if isinstance(stimulus, AntennaStimulus) else "elytra"
            t.last_frequency_hz = stimulus.frequency_hz if isinstance(stimulus, AntennaStimulus) else 0.0
            t.last_stimulus_s = t.time_s
            side = t.last_kind if t.last_kind in ("left", "right") else ""
            t.run_count = (t.run_count + 1 if side == t.run_side else 1) if side else 0
            t.run_side = side
        else:
            t.last_kind, t.last_frequency_hz = "none", 0.0

        motion = self.beetle.advance(self.t_update)
        pose = motion.pose
        k = slice(self._sample_every - 1, None, self._sample_every)
        times = t.time_s + np.arange(1, len(pose.time_s[k]) + 1) / self.mocap_params.rate_hz
        true = np.stack([times, pose.x_mm[k], pose.y_mm[k], pose.heading_rad[k]], axis=1)
        unstable = self.beetle.walker.unstable or not np.all(np.isfinite(true))
        filtered = self.mocap.observe(*np.nan_to_num(true[:, 1:]).T)

        # The first ending event inside this step cuts it short.
        half_x, half_y = self.arena.length_mm / 2, self.arena.width_mm / 2
        off = (np.abs(true[:, 1]) > half_x) | (np.abs(true[:, 2]) > half_y)
        goal = self.path.destination_mm
        reached = np.hypot(filtered[:, 0] - goal[0], filtered[:, 1] - goal[1]) <= self.goal_radius_mm
        timeout = times >= self.max_time_s - 1e-9
        outcome, end = None, len(times)
        if unstable:
            outcome = "unstable"
        else:
            firsts = {}
            for name, hits in (("reached", reached), ("left_floor", off), ("timeout", timeout)):
                idx = np.flatnonzero(hits)
                if len(idx):
                    firsts[name] = int(idx[0])
            if firsts:  # earliest event; on a tie the order above decides
                outcome = min(firsts, key=lambda name: firsts[name])
                end = firsts[outcome] + 1
        true, filtered = true[:end], filtered[:end]
        t.time_s = float(true[-1, 0]) if len(true) else t.time_s
        t.true.append(true)
        t.filtered.append(np.c_[true[:, 0], filtered])

        if unstable:
            obs = self._obs  # never NaN: keep the last valid observation
        else:
            obs = self._observe(filtered)
        # Distance to the path at 10 Hz (the paper samples it every 500 ms), and progress at the end.
        sampled = filtered[max(len(filtered) - 1, 0) % 10 :: 10, :2]
        arc, lateral, _ = self.path.project(sampled)
        new_arc = float(arc[-1])
        w = self.weights
        terms = {
            "progress": w.progress * (new_arc - t.arc_mm) / self.path.length_mm,
            "path_distance": -w.path_distance
            * float(np.mean(np.abs(lateral)))
            / 100.0
            * (end / self.mocap_params.rate_hz),
            "success": w.success if outcome == "reached" else 0.0,
            "left_floor": -w.left_floor if outcome == "left_floor" else 0.0,
            "stimulation": -w.stimulation if stimulus is not None else 0.0,
            "unilateral": -w.unilateral if stimulus is not None and t.run_count == UNILATERAL_LIMIT else 0.0,
        }
        t.arc_mm = new_arc
        reward = float(sum(terms.values()))
        terminated = outcome in ("reached", "left_floor", "unstable")
        truncated = outcome == "timeout"
        t.done = terminated or truncated
        self._obs = obs
        last = true[-1] if len(true) else (t.time_s, math.nan, math.nan, math.nan)
        info = self._info(
            true_pose=tuple(float(v) for v in last[1:]),
            drive=(float(motion.forward_drive[-1]), float(motion.turn_drive[-1])),
            stimulus=record,
            reward_terms=terms,
            unstable=unstable,
        )
        if t.done:
            info.update(self.episode_summary(outcome))
        return obs, reward, terminated, truncated, info

    def _info(self, true_pose, drive, stimulus=None, reward_terms=None, unstable=False) -> dict:
        if stimulus is None:
            stimulus = {"time_s": 0.0, "kind": "none", "side": "", "frequency_hz": 0.0, "response_deg_s": 0.0}
        return {
            "time_s": self._trial.time_s,
            "beetle_id": self.beetle.beetle_id,
            "true_pose": true_pose,
            "drive": drive,
            "stimulus": stimulus,
            "reward_terms": reward_terms or dict.fromkeys(REWARD_TERMS, 0.0),
            "lost_frame_fraction": self.mocap.lost_frame_fraction,
            "unstable": unstable,
            "session": self.beetle.session.to_dict(),
        }

    def episode_summary(self, outcome: str) -> dict:
        """What the metrics need at the end of an episode."""
        t = self._trial
        return {
            "success": outcome == "reached",
            "outcome": outcome,
            "stimuli": list(t.stimuli),
            "trajectory": np.concatenate(t.filtered),
            "true_trajectory": np.concatenate(t.true),
            "navigation_time_s": t.time_s,
        }

    # --------------------------------------------------------------- render
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from beetle_sim.envs.render import render_top_down

        return render_top_down(self)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
