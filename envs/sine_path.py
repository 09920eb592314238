"""``BeetleSim/SinePath-v0``: steer a stimulated beetle along the paper's sine path.

The task's rules are ``beetle_sim.envs.task`` (written once over a batch of trials); this env is
that task at K = 1, on the physics body by default or the reduced one. See ``envs/task.py`` for
the step, the endings, ``OBSERVATION`` and the reward terms.
"""

from __future__ import annotations

from typing import ClassVar

import gymnasium as gym
import numpy as np

from beetle_sim.beetle import Beetle, Beetles, check_backend
from beetle_sim.envs.mocap import MocapParams, load_capture_params
from beetle_sim.envs.task import (
    CONTINUOUS_DEADZONE,
    DEFAULT_DECISION_CLOCK,
    DISCRETE_FREQUENCIES_HZ,
    GOAL_RADIUS_MM,
    LOOKAHEAD_MM,
    MAX_TIME_S,
    OBS_BOUND,
    OBS_INDEX,
    OBSERVATION,
    OUTCOMES,
    REWARD_TERMS,
    UNILATERAL_LIMIT,
    RewardWeights,
    SinePathTask,
    TaskSpec,
    decode_action,
    stimulus_of,
)
from beetle_sim.profiles import DEFAULT_PROFILE
from beetle_sim.response import load_response_params

__all__ = [
    "CONTINUOUS_DEADZONE",
    "DISCRETE_FREQUENCIES_HZ",
    "GOAL_RADIUS_MM",
    "MAX_TIME_S",
    "OBSERVATION",
    "OBS_BOUND",
    "OBS_INDEX",
    "OUTCOMES",
    "REWARD_TERMS",
    "UNILATERAL_LIMIT",
    "RewardWeights",
    "SinePathEnv",
]


class SinePathEnv(gym.Env):
    """The paper's navigation task on one simulated beetle (physics backend by default).

    Reset options: ``beetle_id``, ``new_session``, ``rest_s``, ``session`` (a session record to
    carry on), ``t_update`` and ``reverse`` (this trial's decision interval and direction).
    """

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
        lookahead_mm: float = LOOKAHEAD_MM,
        decision_clock: str = DEFAULT_DECISION_CLOCK,
        start_heading_sd_deg: float = 20.0,
        population_seed: int = 0,
        population_size: int = 1000,
        reward_weights: RewardWeights | dict | None = None,
        mocap: MocapParams | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 640),
        backend: str = "physics",
        beetle: Beetle | None = None,
        profile: str = DEFAULT_PROFILE,
    ):
        check_backend(backend)
        if backend == "reduced" and render_mode is not None:
            raise ValueError("render_mode needs the physics backend (the reduced one has no body to draw)")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if not isinstance(reverse, (bool, np.bool_)):
            raise ValueError(f"reverse must be a bool, got {reverse!r}")
        self.spec_task = TaskSpec(
            action_type=action_type,
            path_amplitude_mm=path_amplitude_mm,
            path_wavelength_mm=path_wavelength_mm,
            waypoints_mm=waypoints_mm,
            t_update=t_update,
            max_time_s=max_time_s,
            goal_radius_mm=goal_radius_mm,
            lookahead_mm=lookahead_mm,
            decision_clock=decision_clock,
            start_heading_sd_deg=start_heading_sd_deg,
            population_size=population_size,
            reward_weights=reward_weights if reward_weights is not None else RewardWeights(),
            mocap=mocap or load_capture_params(profile),
        )
        if beetle is None:
            params = load_response_params(profile=profile)
            beetle = Beetle(population_seed=population_seed, backend=backend, params=params)
        self.beetle = beetle
        self.task = SinePathTask(self.spec_task, 1, beetles=self.beetle.batch)
        self.reverse = bool(reverse)
        self.task.reverse[0] = self.reverse
        self.render_mode = render_mode
        self.render_size = render_size
        self.backend = self.task.backend
        self.action_space = self.spec_task.action_space
        self.observation_space = self.spec_task.observation_space
        self._renderer = None

    # Task constants, readable from the env as before.
    t_update = property(lambda self: float(self.task.t_update[0]))
    action_type = property(lambda self: self.spec_task.action_type)
    max_time_s = property(lambda self: self.spec_task.max_time_s)
    goal_radius_mm = property(lambda self: self.spec_task.goal_radius_mm)
    lookahead_mm = property(lambda self: self.spec_task.lookahead_mm)
    weights = property(lambda self: self.spec_task.reward_weights)
    mocap_params = property(lambda self: self.spec_task.mocap)
    arena = property(lambda self: self.task.arena)

    @property
    def path(self):
        return self.task.path(0)

    @property
    def carrot_mm(self) -> np.ndarray:
        return self.task.carrot_mm[0]

    def trail(self) -> np.ndarray:
        """The filtered trajectory so far, (n, 4): time, x, y, heading."""
        parts = self.task.filtered[0]
        return np.concatenate(parts) if parts else np.zeros((0, 4))

    def decode_action(self, action):
        """The stimulus an action delivers (or None), with a clear error for invalid actions."""
        return stimulus_of(*decode_action(self.action_type, action))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        options.setdefault("reverse", self.reverse)
        if seed is not None or self.task.np_random[0] is None:
            self.task.np_random[0] = self.np_random  # one generator, the env's
        return self.task.reset(0, None, options)

    def step(self, action):
        obs, reward, terminated, truncated, infos = self.task.step([0], [action])
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), infos[0]

    def episode_summary(self, outcome: str) -> dict:
        return self.task.episode_summary(0, outcome)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from beetle_sim.envs.render import render_top_down

        return render_top_down(self)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def make_task(
    num: int, backend: str, population_seed: int = 0, params=None, record: bool = True, threads=None, **spec
) -> SinePathTask:
    """K trials of the task on K beetles of one population (``threads``: physics cores, default all)."""
    beetles = Beetles(num, backend, population_seed, params, threads=threads)
    return SinePathTask(TaskSpec(**spec), num, beetles=beetles, record=record)
