"""The reduced backend batched: K protocol-style sine-path sessions stepped together in numpy.

``BatchedReducedEnv`` is a stable-baselines3 ``VecEnv`` holding K independent copies of
``ProtocolEnv(backend="reduced")`` (``beetle_sim.envs.session``): the same fitted response model
(``ResponseParams``, ``draw_traits``, the session's attenuation), the same drive map and reduced
body, the same motion-capture model, observation, reward and endings, written over arrays of K
envs so that one step costs about what one env's step costs in Python. The single env is the
reference: ``tests/test_batched.py`` checks the two agree in distribution (they draw their
random numbers in another order, so not sample by sample), and ``beetle-sim bench`` measures
both. Two simplifications, both below the experiment's resolution:

- the drive map and the reduced body are composed once into a table over (desired speed, yaw
  rate), 1 mm/s x 2 deg/s, read bilinearly (desired motion beyond 0-200 mm/s, ±400 deg/s is
  clamped to it: the drive map saturates well inside);
- a trial keeps its ``EVENT_SLOTS`` latest stimuli: at t_update >= 0.5 s the oldest one then
  is >= 4 s old, past 8 decay times of the slowest (elytra) response.

Environments that end are reset at once, as vector envs do; the final observation is in
``infos[k]["terminal_observation"]``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from beetle_sim.body import Arena
from beetle_sim.drive_map import load_drive_map
from beetle_sim.envs.mocap import MocapParams
from beetle_sim.envs.path import Path
from beetle_sim.envs.session import PROTOCOL_REST_S, PROTOCOL_T_UPDATES, PROTOCOL_TRIALS_PER_BEETLE, ProtocolEnv
from beetle_sim.envs.sine_path import (
    CONTINUOUS_DEADZONE,
    DISCRETE_FREQUENCIES_HZ,
    GOAL_RADIUS_MM,
    MAX_TIME_S,
    OBS_BOUND,
    OBSERVATION,
    UNILATERAL_LIMIT,
    RewardWeights,
)
from beetle_sim.reduced import ReducedBody
from beetle_sim.response import draw_traits, graded_rate, load_response_params, train_response
from beetle_sim.stimuli import ANTENNA_FREQUENCY_RANGE_HZ, AntennaStimulus, ElytraStimulus

EVENT_SLOTS = 8
SPEED_TABLE = np.arange(0.0, 200.0 + 1e-9, 1.0)
YAW_TABLE = np.arange(-400.0, 400.0 + 1e-9, 2.0)
NONE, ELYTRA, LEFT, RIGHT = 0, 1, 2, 3
"""Stimulus kinds; LEFT/RIGHT - 2 is the antenna's channel index (left, right, elytra = 2)."""
_ANTENNA_S = AntennaStimulus("left", 10.0).duration_s
_ELYTRA_S = ElytraStimulus().duration_s


class MotionTable:
    """The reduced body's steady motion for the drive the drive map asks for, tabulated."""

    def __init__(self, drive_map, body: ReducedBody):
        speed, yaw = np.meshgrid(SPEED_TABLE, YAW_TABLE, indexing="ij")
        forward, turn = drive_map(speed.ravel(), yaw.ravel())
        self.table = body.steady_motion(forward, turn).reshape(*speed.shape, 2)

    def __call__(self, speed: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """(..., 2) motion (speed mm/s, yaw rate deg/s) for desired speed and yaw arrays."""
        s = np.clip(speed, SPEED_TABLE[0], SPEED_TABLE[-1]) - SPEED_TABLE[0]
        w = np.clip(yaw, YAW_TABLE[0], YAW_TABLE[-1]) - YAW_TABLE[0]
        ds, dw = SPEED_TABLE[1] - SPEED_TABLE[0], YAW_TABLE[1] - YAW_TABLE[0]
        i = np.minimum((s / ds).astype(int), len(SPEED_TABLE) - 2)
        j = np.minimum((w / dw).astype(int), len(YAW_TABLE) - 2)
        a, b = (s / ds - i)[..., None], (w / dw - j)[..., None]
        t = self.table
        return (1 - a) * ((1 - b) * t[i, j] + b * t[i, j + 1]) + a * ((1 - b) * t[i + 1, j] + b * t[i + 1, j + 1])


class NearProjector:
    """``Path.project`` for many points at once, through a k-d tree of points along the path:
    only the segments holding the ``candidates`` nearest of them are measured exactly. Equal to
    the brute-force projection wherever the nearest segment holds one of them (points near the
    path, where a beetle is; ``tests/test_batched.py``)."""

    def __init__(self, path: Path, spacing_mm: float = 2.0, candidates: int = 6):
        from scipy.spatial import cKDTree

        self.path = path
        pts, seg_of = [], []
        for k, (start, seg, length) in enumerate(zip(path._start, path._seg, path._seg_len, strict=True)):
            m = max(1, math.ceil(length / spacing_mm))
            pts.append(start + np.linspace(0.0, 1.0, m, endpoint=False)[:, None] * seg)
            seg_of.append(np.full(m, k))
        pts.append(path.points[-1:])
        seg_of.append([len(path._seg) - 1])
        self.tree = cKDTree(np.concatenate(pts))
        self.seg_of = np.concatenate(seg_of)
        self.candidates = candidates

    def project(self, xy_mm):
        p = np.asarray(xy_mm, dtype=float)
        flat = p.reshape(-1, 2)
        _, near = self.tree.query(flat, k=self.candidates)
        segs = self.seg_of[near]  # (n, c) candidate segments
        start, seg, length = self.path._start[segs], self.path._seg[segs], self.path._seg_len[segs]
        rel = flat[:, None, :] - start
        t = np.clip(np.einsum("ncd,ncd->nc", rel, seg) / length**2, 0.0, 1.0)
        offset = rel - t[..., None] * seg
        dist2 = np.einsum("ncd,ncd->nc", offset, offset)
        best = np.argmin(dist2, axis=1)
        rows = np.arange(len(flat))
        k, tk, off, sk = segs[rows, best], t[rows, best], offset[rows, best], seg[rows, best]
        cross = sk[:, 0] * off[:, 1] - sk[:, 1] * off[:, 0]
        lateral = np.sign(cross) * np.sqrt(dist2[rows, best])
        arc = self.path._cum[k] + tk * self.path._seg_len[k]
        heading = np.arctan2(sk[:, 1], sk[:, 0])
        shape = p.shape[:-1]
        return arc.reshape(shape), lateral.reshape(shape), heading.reshape(shape)


def _wrap(angle):
    return (angle + math.pi) % (2 * math.pi) - math.pi


class BatchedReducedEnv(VecEnv):
    """K protocol-style sessions on the reduced backend (see the module)."""

    def __init__(
        self,
        num_envs: int = 64,
        action_type: str = "discrete",
        t_updates=PROTOCOL_T_UPDATES,
        trials_per_beetle: int = PROTOCOL_TRIALS_PER_BEETLE,
        rest_s: float = PROTOCOL_REST_S,
        population_seed: int = 1,
        population_size: int = 1000,
        max_time_s: float = MAX_TIME_S,
        goal_radius_mm: float = GOAL_RADIUS_MM,
        lookahead_mm: float = 60.0,
        start_heading_sd_deg: float = 20.0,
        reward_weights: RewardWeights | None = None,
        mocap: MocapParams | None = None,
        response_overrides: dict | None = None,
        seed: int = 0,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or not 1 <= num_envs <= 100_000:
            raise ValueError(f"num_envs must be an integer in [1, 100000], got {num_envs!r}")
        # One scalar env checks every argument the same way and lends its spaces.
        probe = ProtocolEnv(
            t_updates=t_updates,
            trials_per_beetle=trials_per_beetle,
            rest_s=rest_s,
            action_type=action_type,
            backend="reduced",
            population_seed=population_seed,
            population_size=population_size,
            max_time_s=max_time_s,
            goal_radius_mm=goal_radius_mm,
            lookahead_mm=lookahead_mm,
            start_heading_sd_deg=start_heading_sd_deg,
            reward_weights=reward_weights,
            mocap=mocap,
        )
        self.render_mode = None
        super().__init__(num_envs, probe.observation_space, probe.action_space)
        self.action_type = action_type
        self.t_updates = np.array(probe.t_updates)
        self.trials_per_beetle, self.rest_s = trials_per_beetle, float(rest_s)
        self.population_seed, self.population_size = population_seed, population_size
        self.max_time_s, self.goal_radius_mm = float(max_time_s), float(goal_radius_mm)
        self.lookahead_mm, self.start_heading_sd = float(lookahead_mm), math.radians(start_heading_sd_deg)
        self.weights = probe.env.weights
        self.mp = probe.env.mocap_params
        self.params = load_response_params(**(response_overrides or {}))
        drive_map = load_drive_map()
        self.body = ReducedBody(drive_map)
        self.motion = MotionTable(drive_map, self.body)
        self.dt = self.body.dt
        self.rate = self.mp.rate_hz
        if abs(self.rate * self.dt - 1.0) > 1e-9:
            raise ValueError("the batched backend samples the capture at every body step (100 Hz)")
        self.arena = Arena()
        sine = Path.sine(arena=self.arena)
        self.paths = (sine, sine.reversed())
        self._projectors = tuple(NearProjector(path) for path in self.paths)
        self._scale = np.array([scale for _, _, scale in OBSERVATION])
        self.rng = np.random.default_rng(seed)
        self._seed = seed
        self._actions = None
        self._allocate()

    # ------------------------------------------------------------ state
    def _allocate(self) -> None:
        k, p, mp = self.num_envs, self.params, self.mp
        z = np.zeros
        self.trial = z(k, int)
        self.beetle_id = z(k, int)
        self.gain = np.ones((k, 2))
        self.elytra_gain = np.ones(k)
        self.free_speed = np.full(k, p.free_speed_mm_s)
        self.wander_sd = np.full(k, p.wander_yaw_sd_deg_s)
        self.habituation = np.full(k, p.habituation_per_stimulus)
        # Session (beetle_sim.response.SessionState), channels left, right, elytra.
        self.clock = z(k)
        self.resp = np.ones((k, 3))
        self.last_channel_s = np.full((k, 3), -np.inf)
        self.uni_side = np.full(k, -1)
        self.uni_count = z(k, int)
        # Trial.
        self.t_update = np.full(k, self.t_updates[0])
        self.reverse = z(k, bool)
        self.time = z(k)
        self.start_clock = z(k)
        self.speed_state, self.wander_state = z(k), z(k)
        self.paused = z(k, bool)
        self.next_switch = np.full(k, np.inf)
        self.ev_time = np.full((k, EVENT_SLOTS), -1e9)
        self.ev_yaw, self.ev_speed = z((k, EVENT_SLOTS)), z((k, EVENT_SLOTS))
        self.ev_dur = np.full((k, EVENT_SLOTS), _ANTENNA_S)
        self.ev_count = z(k, int)
        self.pose = z((k, 3))
        self.body_motion = z((k, 2))
        # Motion capture (beetle_sim.envs.mocap.MotionCapture).
        width = max(1, round(mp.filter_window_s * mp.rate_hz))
        self.width = width
        self.p_lose, self.lost = z(k), z(k, bool)
        self.hist, self.hist_valid = z((k, width - 1, 4)), z((k, width - 1), bool)
        self.filtered = z((k, 3))
        self.frames, self.lost_frames = z(k, int), z(k, int)
        self.recent = z((k, round(0.5 * self.rate) + 1, 3))
        self.recent_n = z(k, int)
        # Env bookkeeping (beetle_sim.envs.sine_path._Trial).
        self.last_kind, self.last_freq = z(k, int), z(k)
        self.last_stim_s = np.full(k, -np.inf)
        self.run_side, self.run_count = np.full(k, -1), z(k, int)
        self.arc = z(k)
        self.obs = z((k, len(OBSERVATION)), dtype=np.float32)
        p_recover = 1.0 - math.exp(-(1.0 / mp.loss_burst_s) / mp.rate_hz)
        self.p_recover = p_recover

    def _reset_envs(self, idx: np.ndarray) -> None:
        """Start the next protocol trial in envs ``idx`` (a new beetle every trials_per_beetle)."""
        p, mp, rng = self.params, self.mp, self.rng
        for e in idx:
            index = self.trial[e] % self.trials_per_beetle
            if index == 0:
                self.beetle_id[e] = int(rng.integers(self.population_size))
                t = draw_traits(p, int(self.beetle_id[e]), self.population_seed)
                self.gain[e], self.elytra_gain[e] = t.antenna_gain, t.elytra_gain
                self.free_speed[e], self.wander_sd[e] = t.free_speed_mm_s, t.wander_yaw_sd_deg_s
                self.habituation[e] = t.habituation_per_stimulus
                self.clock[e], self.resp[e], self.last_channel_s[e] = 0.0, 1.0, -np.inf
                self.uni_side[e], self.uni_count[e] = -1, 0
            else:
                self._recover(np.array([e]), self.clock[e] + self.rest_s)
            self.t_update[e] = self.t_updates[int(rng.integers(len(self.t_updates)))]
            self.reverse[e] = bool(index % 2)
            self.trial[e] += 1
        n = len(idx)
        if not n:
            return
        self.time[idx], self.start_clock[idx] = 0.0, self.clock[idx]
        self.speed_state[idx], self.wander_state[idx] = rng.standard_normal(n), rng.standard_normal(n)
        self.paused[idx] = False
        rate = p.pause_rate_per_s
        self.next_switch[idx] = rng.exponential(1.0 / rate, n) if rate > 0 else np.inf
        self.ev_time[idx], self.ev_yaw[idx], self.ev_speed[idx], self.ev_count[idx] = -1e9, 0.0, 0.0, 0
        heading = np.empty(n)
        for r, path in enumerate(self.paths):
            sel = self.reverse[idx] == bool(r)
            heading[sel] = float(path.heading_at(0.0))
        heading += self.start_heading_sd * np.clip(rng.standard_normal(n), -2.0, 2.0)
        origin = np.where(self.reverse[idx, None], self.paths[1].origin_mm, self.paths[0].origin_mm)
        self.pose[idx] = np.c_[origin, heading]
        self.body_motion[idx] = 0.0
        fraction = rng.beta(mp.loss_alpha, mp.loss_beta, n)
        recover = 1.0 / mp.loss_burst_s
        lose = recover * fraction / np.maximum(1.0 - fraction, 1e-9)
        self.p_lose[idx] = 1.0 - np.exp(-lose / mp.rate_hz)
        self.lost[idx] = rng.random(n) < fraction
        self.hist[idx], self.hist_valid[idx] = 0.0, False
        self.filtered[idx] = self.pose[idx]
        self.frames[idx], self.lost_frames[idx] = 0, 0
        self.last_kind[idx], self.last_freq[idx], self.last_stim_s[idx] = NONE, 0.0, -np.inf
        self.run_side[idx], self.run_count[idx], self.arc[idx] = -1, 0, 0.0
        first = self._capture(idx, self.pose[idx][:, None, :], np.ones(n, int))
        self.recent[idx, 0], self.recent_n[idx] = first[:, 0], 1
        self.obs[idx] = self._observe(idx, first[:, 0], np.zeros(n), np.zeros(n), now=np.zeros(n))

    def _recover(self, idx: np.ndarray, clock: np.ndarray) -> None:
        keep = np.exp(-np.maximum(clock - self.clock[idx], 0.0) / self.params.recovery_tau_s)
        self.resp[idx] = 1.0 - (1.0 - self.resp[idx]) * keep[..., None]
        self.clock[idx] = np.maximum(self.clock[idx], clock)

    # ----------------------------------------------------------- actions
    def _decode(self, actions) -> tuple[np.ndarray, np.ndarray]:
        """Stimulus kind and frequency per env, with the scalar env's errors for bad actions."""
        k = self.num_envs
        a = np.asarray(actions)
        if self.action_type == "discrete":
            a = a.reshape(-1) if a.shape in ((k,), (k, 1)) else a
            if a.shape != (k,) or not np.issubdtype(a.dtype, np.integer):
                raise ValueError(f"discrete actions must be {k} integers in [0, {self.action_space.n - 1}], got {a!r}")
            if np.any((a < 0) | (a >= self.action_space.n)):
                raise ValueError(f"discrete actions must be in [0, {self.action_space.n - 1}], got {a.tolist()}")
            m = len(DISCRETE_FREQUENCIES_HZ)
            kind = np.where(a == 0, NONE, np.where(a == 1, ELYTRA, np.where(a - 2 < m, LEFT, RIGHT)))
            freq = np.where(a >= 2, np.asarray(DISCRETE_FREQUENCIES_HZ)[np.maximum(a - 2, 0) % m], 0.0)
            return kind, freq
        a = np.asarray(a, dtype=float)
        if a.shape != (k, 2):
            raise ValueError(f"continuous actions must have shape ({k}, 2) = (turn, thrust), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"continuous actions must be finite, got {a.tolist()}")
        if np.any(np.abs(a) > 1.0 + 1e-6):
            raise ValueError(f"continuous actions must be in [-1, 1]^2, got {a.tolist()}")
        turn, thrust = a[:, 0], a[:, 1]
        low, high = ANTENNA_FREQUENCY_RANGE_HZ
        freq = np.clip(low + (high - low) * (np.abs(turn) - CONTINUOUS_DEADZONE) / (1 - CONTINUOUS_DEADZONE), low, high)
        steer = np.abs(turn) >= CONTINUOUS_DEADZONE
        kind = np.where(steer, np.where(turn > 0, RIGHT, LEFT), np.where(thrust > 0, ELYTRA, NONE))
        return kind, np.where(steer, freq, 0.0)

    def _deliver(self, kind: np.ndarray, freq: np.ndarray) -> None:
        """SessionState.register and ResponseModel.deliver, for the envs that stimulate."""
        p, rng = self.params, self.rng
        idx = np.flatnonzero(kind != NONE)
        if not len(idx):
            return
        now = self.start_clock[idx] + self.time[idx]
        self._recover(idx, now)
        kinds = kind[idx]
        antenna = kinds != ELYTRA
        channel = np.where(antenna, kinds - LEFT, 2)
        multiplier = self.resp[idx, channel].copy()
        recent = now - self.last_channel_s[idx, channel] < p.unilateral_reset_s
        count = np.where((self.uni_side[idx] == channel) & recent, self.uni_count[idx] + 1, 1)
        self.uni_side[idx] = np.where(antenna, channel, -1)
        self.uni_count[idx] = np.where(antenna, count, 0)
        block = 1.0 / (1.0 + (count / p.unilateral_half_count) ** p.unilateral_steepness)
        multiplier *= np.where(antenna, block, 1.0)
        self.resp[idx, channel] *= 1.0 - self.habituation[idx]
        self.last_channel_s[idx, channel] = now
        intra_sd = math.sqrt(1.0 - p.inter_beetle_fraction) * np.where(
            antenna, np.asarray(p.gain_log_sd)[np.minimum(channel, 1)], p.elytra_log_sd
        )
        noise = np.exp(intra_sd * rng.standard_normal(len(idx)) - 0.5 * intra_sd**2)
        side = np.minimum(channel, 1)
        rates = np.where(
            side == 0,
            graded_rate(p.yaw_rate_knots_hz, p.yaw_rate_deg_s[0], freq[idx]),
            graded_rate(p.yaw_rate_knots_hz, p.yaw_rate_deg_s[1], freq[idx]),
        )
        sign = np.where(side == 1, 1.0, -1.0)  # AntennaStimulus.turn_sign: the left antenna turns right
        gain_yaw = self.gain[idx, side] * noise * multiplier
        yaw = np.where(antenna, sign * np.maximum(rates, 0.0) * gain_yaw, 0.0)
        speed = np.where(antenna, 0.0, p.elytra_gain_mm_s * self.elytra_gain[idx] * noise * multiplier)
        slot = self.ev_count[idx] % EVENT_SLOTS
        self.ev_time[idx, slot], self.ev_yaw[idx, slot], self.ev_speed[idx, slot] = self.time[idx], yaw, speed
        self.ev_dur[idx, slot] = np.where(antenna, _ANTENNA_S, _ELYTRA_S)
        self.ev_count[idx] += 1
        woken = idx[self.paused[idx]]
        if len(woken):  # a stimulus startles a resting beetle into walking
            self.paused[woken] = False
            rate = p.pause_rate_per_s
            self.next_switch[woken] = self.time[woken] + (
                rng.exponential(1.0 / rate, len(woken)) if rate > 0 else np.inf
            )

    # ------------------------------------------------------------ dynamics
    def _ou(self, n: int, keep: float, state: np.ndarray, steps: np.ndarray) -> np.ndarray:
        noise = math.sqrt(1.0 - keep * keep) * self.rng.standard_normal((self.num_envs, n))
        values, _ = lfilter([1.0], [1.0, -keep], noise, axis=1, zi=(keep * state)[:, None])
        state[:] = values[np.arange(self.num_envs), steps - 1]
        return values

    def _walking(self, times: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """ResponseModel._walking_mask per env; only envs with a bout switch in the step loop."""
        walking = np.repeat(~self.paused[:, None], times.shape[1], axis=1)
        ends = times[np.arange(self.num_envs), steps - 1]
        p, rng = self.params, self.rng
        for e in np.flatnonzero(self.next_switch <= ends):
            t, start = times[e], times[e, 0]
            walking[e] = True
            while True:
                if self.paused[e]:
                    walking[e, (t >= start) & (t < self.next_switch[e])] = False
                if self.next_switch[e] > ends[e]:
                    break
                start = self.next_switch[e]
                self.paused[e] = not self.paused[e]
                if self.paused[e]:
                    bout = float(rng.exponential(p.pause_mean_s))
                else:
                    bout = float(rng.exponential(1.0 / p.pause_rate_per_s)) if p.pause_rate_per_s > 0 else np.inf
                self.next_switch[e] = start + bout
        return walking

    def _advance(self, steps: np.ndarray) -> np.ndarray:
        """Run every env ``steps[e]`` body steps; return the true poses (K, n_max, 3)."""
        p, k, dt = self.params, self.num_envs, self.dt
        n = int(steps.max())
        rows = np.arange(k)
        times = self.time[:, None] + dt * np.arange(1, n + 1)
        speed_noise = self._ou(n, math.exp(-dt / p.speed_tau_s), self.speed_state, steps)
        wander = self._ou(n, math.exp(-dt / p.wander_tau_s), self.wander_state, steps)
        walking = self._walking(times, steps)
        speed = self.free_speed[:, None] * np.maximum(1.0 + p.speed_fluctuation * speed_noise, 0.0) * walking
        yaw = self.wander_sd[:, None] * wander * walking
        # Only stimuli still acting (the scalar model's horizon), active slots first.
        horizon = 10.0 * max(p.decay_tau_s, p.elytra_decay_tau_s)
        active = self.time[:, None] - self.ev_time <= self.ev_dur + p.latency_s + horizon
        m = int(active.sum(axis=1).max())
        induced = np.zeros_like(speed)
        if m:
            order = np.argsort(~active, axis=1, kind="stable")[:, :m]
            live = np.take_along_axis(active, order, axis=1)
            ev_time, ev_dur = (np.take_along_axis(a, order, axis=1) for a in (self.ev_time, self.ev_dur))
            ev_yaw, ev_speed = (np.take_along_axis(a, order, axis=1) * live for a in (self.ev_yaw, self.ev_speed))
            elytra = (ev_speed != 0.0)[:, None, :]  # each slot is one kind of response
            shape = train_response(
                times[:, :, None] - ev_time[:, None, :],
                p.latency_s,
                np.where(elytra, p.elytra_rise_tau_s, p.rise_tau_s),
                ev_dur[:, None, :],
                np.where(elytra, p.elytra_decay_tau_s, p.decay_tau_s),
            )
            induced = np.einsum("knm,km->kn", shape, ev_yaw)
            speed += np.einsum("knm,km->kn", shape, ev_speed)
        speed += p.turn_run_mm_per_deg * np.abs(induced)
        steady = self.motion(speed, yaw + induced)
        keep = self.body._keep
        motion = np.empty_like(steady)
        for j in range(2):  # the gait's amplitude lag, as ReducedBody.advance
            motion[..., j], _ = lfilter(
                [1 - keep], [1, -keep], steady[..., j], axis=1, zi=(keep * self.body_motion[:, j])[:, None]
            )
        heading = self.pose[:, 2:3] + np.cumsum(np.radians(motion[..., 1]) * dt, axis=1)
        x = self.pose[:, 0:1] + np.cumsum(motion[..., 0] * np.cos(heading) * dt, axis=1)
        y = self.pose[:, 1:2] + np.cumsum(motion[..., 0] * np.sin(heading) * dt, axis=1)
        last = steps - 1
        self.pose = np.c_[x[rows, last], y[rows, last], heading[rows, last]]
        self.body_motion = motion[rows, last]
        self.time = times[rows, last]
        self._recover(rows, self.start_clock + self.time)
        return np.stack([x, y, _wrap(heading)], axis=-1)

    def _capture(self, idx: np.ndarray, true: np.ndarray, frames: np.ndarray) -> np.ndarray:
        """MotionCapture.observe for envs ``idx``: (m, n, 3) true poses, ``frames[e]`` valid."""
        mp, rng = self.mp, self.rng
        m, n, _ = true.shape
        draws = rng.random((m, n))
        sd = np.array([mp.position_noise_mm, mp.position_noise_mm, math.radians(mp.heading_noise_deg)])
        noise = rng.standard_normal((m, n, 3)) * sd
        lost = np.empty((m, n), dtype=bool)
        state, p_lose = self.lost[idx].copy(), self.p_lose[idx]
        valid = np.arange(n)[None, :] < frames[:, None]
        for j in range(n):  # the two-state Markov chain of marker loss
            new = np.where(state, draws[:, j] >= self.p_recover, draws[:, j] < p_lose)
            state = np.where(valid[:, j], new, state)
            lost[:, j] = new
        self.lost[idx] = state
        self.frames[idx] += frames
        self.lost_frames[idx] += (lost & valid).sum(axis=1)
        heading = true[..., 2] + noise[..., 2]
        values = np.stack(
            [true[..., 0] + noise[..., 0], true[..., 1] + noise[..., 1], np.sin(heading), np.cos(heading)], -1
        )
        all_values = np.concatenate([self.hist[idx], values], axis=1)
        all_valid = np.concatenate([self.hist_valid[idx], ~lost], axis=1)
        cum = np.cumsum(np.concatenate([all_values * all_valid[..., None], all_valid[..., None]], axis=-1), axis=1)
        cum = np.concatenate([np.zeros((m, 1, 5)), cum], axis=1)
        w = self.width
        sums = cum[:, w:] - cum[:, :-w]
        count = sums[..., 4]
        have = count > 0
        means = sums[..., :4] / np.where(have, count, 1.0)[..., None]
        filtered = np.stack([means[..., 0], means[..., 1], np.arctan2(means[..., 2], means[..., 3])], axis=-1)
        hold = np.maximum.accumulate(np.where(have, np.arange(n)[None, :], -1), axis=1)
        picked = np.take_along_axis(filtered, np.maximum(hold, 0)[..., None], axis=1)
        out = np.where((hold >= 0)[..., None], picked, self.filtered[idx][:, None, :])
        rows = np.arange(m)
        self.filtered[idx] = out[rows, frames - 1]
        if w > 1:
            take = frames[:, None] + np.arange(w - 1)[None, :]
            self.hist[idx] = np.take_along_axis(all_values, take[..., None], axis=1)
            self.hist_valid[idx] = np.take_along_axis(all_valid, take, axis=1)
        return out

    # --------------------------------------------------------- observation
    def _project(self, idx: np.ndarray, xy: np.ndarray):
        """Project (m, ..., 2) points of envs ``idx`` onto each env's own path."""
        arc, lateral, tangent = (np.empty(xy.shape[:-1]) for _ in range(3))
        for r, projector in enumerate(self._projectors):
            sel = self.reverse[idx] == bool(r)
            if sel.any():
                arc[sel], lateral[sel], tangent[sel] = projector.project(xy[sel])
        return arc, lateral, tangent

    def _observe(self, idx, pose: np.ndarray, speed: np.ndarray, turn_rate: np.ndarray, now: np.ndarray) -> np.ndarray:
        """The scalar env's observation for envs ``idx`` at trial time ``now``."""
        x, y, heading = pose[:, 0], pose[:, 1], pose[:, 2]
        arc, lateral, tangent = self._project(idx, pose[:, :2])
        ahead, goal = np.empty((len(idx), 2)), np.empty((len(idx), 2))
        for r, path in enumerate(self.paths):
            sel = self.reverse[idx] == bool(r)
            ahead[sel] = path.point_at(arc[sel] + self.lookahead_mm)
            goal[sel] = path.destination_mm
        dx, dy = ahead[:, 0] - x, ahead[:, 1] - y
        kinds = self.last_kind[idx]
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
                np.minimum(now - self.last_stim_s[idx], 10.0),
                kinds == NONE,
                kinds == ELYTRA,
                kinds == LEFT,
                kinds == RIGHT,
                self.last_freq[idx],
                self.run_count[idx],
            ],
            axis=1,
        )
        return np.clip(values / self._scale, -OBS_BOUND, OBS_BOUND).astype(np.float32)

    # ------------------------------------------------------------- VecEnv
    def reset(self):
        if self._seeds and self._seeds[0] is not None:
            self.rng = np.random.default_rng(self._seeds[0])
        self._reset_seeds()
        self._allocate()
        self._reset_envs(np.arange(self.num_envs))
        return self.obs.copy()

    def step_async(self, actions) -> None:
        self._actions = actions

    def step_wait(self):
        k, w = self.num_envs, self.weights
        kind, freq = self._decode(self._actions)
        stimulated = kind != NONE
        self._deliver(kind, freq)
        self.last_stim_s = np.where(stimulated, self.time, self.last_stim_s)
        self.last_kind, self.last_freq = kind, np.where(kind >= LEFT, freq, 0.0)
        side = np.where(kind >= LEFT, kind - LEFT, -1)
        run = np.where(side == self.run_side, self.run_count + 1, 1)
        self.run_count = np.where(stimulated, np.where(side >= 0, run, 0), self.run_count)
        self.run_side = np.where(stimulated, side, self.run_side)

        start_time = self.time.copy()
        steps = np.maximum(1, np.round(self.t_update / self.dt).astype(int))
        true = self._advance(steps)
        n = true.shape[1]
        rows, cols = np.arange(k), np.arange(n)[None, :]
        filtered = self._capture(rows, true, steps)
        times = start_time[:, None] + (cols + 1) / self.rate
        valid = cols < steps[:, None]
        goal = np.where(self.reverse[:, None], self.paths[1].destination_mm, self.paths[0].destination_mm)
        off = (np.abs(true[..., 0]) > self.arena.length_mm / 2) | (np.abs(true[..., 1]) > self.arena.width_mm / 2)
        reached = (
            np.hypot(filtered[..., 0] - goal[:, None, 0], filtered[..., 1] - goal[:, None, 1]) <= self.goal_radius_mm
        )
        timeout = times >= self.max_time_s - 1e-9
        first = {}
        for name, hits in (("reached", reached), ("left_floor", off), ("timeout", timeout)):
            hits = hits & valid
            first[name] = np.where(hits.any(axis=1), hits.argmax(axis=1), n + 1)
        earliest = np.minimum(np.minimum(first["reached"], first["left_floor"]), first["timeout"])
        done = earliest <= n
        # On a tie the order reached, left_floor, timeout decides, as in the scalar env.
        outcome = np.where(first["reached"] == earliest, 0, np.where(first["left_floor"] == earliest, 1, 2))
        end = np.where(done, earliest + 1, steps)
        trial_time = times[rows, end - 1]

        # Observation of each env's last frame (speed and turn rate over the last 0.5 s).
        span = np.minimum(end, self.recent.shape[1])
        last = filtered[rows, end - 1]
        head = filtered[rows, end - span]
        seconds = np.maximum((span - 1) / self.rate, 1e-9)
        moving = span > 1
        speed = np.where(moving, np.hypot(last[:, 0] - head[:, 0], last[:, 1] - head[:, 1]) / seconds, 0.0)
        turn_rate = np.where(moving, np.degrees(_wrap(last[:, 2] - head[:, 2])) / seconds, 0.0)
        obs = self._observe(rows, last, speed, turn_rate, now=trial_time)  # the trial's clock, cut at its end

        # Reward terms from the distance to the path at 10 Hz, as the scalar env.
        sample = (end[:, None] - 1) % 10 + 10 * np.arange(math.ceil(n / 10) + 1)[None, :]
        in_step = sample < end[:, None]
        pts = filtered[rows[:, None], np.minimum(sample, n - 1), :2]
        arc, lateral, _ = self._project(rows, pts)
        mean_lateral = (np.abs(lateral) * in_step).sum(axis=1) / in_step.sum(axis=1)
        new_arc = arc[rows, (end - 1) // 10]
        length = self.paths[0].length_mm
        rewards = (
            w.progress * (new_arc - self.arc) / length
            - w.path_distance * mean_lateral / 100.0 * (end / self.rate)
            + np.where(done & (outcome == 0), w.success, 0.0)
            - np.where(done & (outcome == 1), w.left_floor, 0.0)
            - np.where(stimulated, w.stimulation, 0.0)
            - np.where(stimulated & (self.run_count == UNILATERAL_LIMIT), w.unilateral, 0.0)
        )
        self.arc = new_arc
        self.obs = obs
        infos = [{} for _ in range(k)]
        ended = np.flatnonzero(done)
        names = ("reached", "left_floor", "timeout")
        for e in ended:
            infos[e] = {
                "terminal_observation": obs[e].copy(),
                "is_success": bool(outcome[e] == 0),
                "outcome": names[outcome[e]],
                "TimeLimit.truncated": bool(outcome[e] == 2),
                "navigation_time_s": float(trial_time[e]),
                "beetle_id": int(self.beetle_id[e]),
                "t_update": float(self.t_update[e]),
                "lost_frame_fraction": float(self.lost_frames[e] / max(self.frames[e], 1)),
            }
        self._reset_envs(ended)
        return self.obs.copy(), rewards.astype(np.float32), done, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [getattr(self, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]
