"""Vector envs of K protocol sessions stepped together, on either body backend.

``BatchedEnv`` is a stable-baselines3 ``VecEnv`` over ``SinePathTask`` (``beetle_sim.envs.task``),
the same task rules ``SinePathEnv`` and ``ProtocolEnv`` run at K = 1, with one
``ProtocolSchedule`` per env: env ``e`` with seed ``s`` is ``ProtocolEnv`` reset with seed
``s + e``, step for step (``tests/test_batched.py``). ``BatchedReducedEnv`` is it on the reduced
backend (for training: K sessions in numpy), ``BatchedPhysicsEnv`` on the physics backend (K
MuJoCo bodies stepped on all cores through ``mujoco.rollout``). A GPU backend would be another
``Body`` under the same shell.

Environments that end are reset at once, as vector envs do; the final observation is in
``infos[k]["terminal_observation"]``.
"""

from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from beetle_sim.envs.mocap import MocapParams
from beetle_sim.envs.sine_path import make_task
from beetle_sim.envs.task import (
    DEFAULT_DECISION_CLOCK,
    GOAL_RADIUS_MM,
    LOOKAHEAD_MM,
    MAX_TIME_S,
    REST_S,
    T_UPDATES,
    TRIALS_PER_BEETLE,
    ProtocolSchedule,
    RewardWeights,
)
from beetle_sim.profiles import DEFAULT_PROFILE, model_params
from beetle_sim.validation import check_count


class BatchedEnv(VecEnv):
    """K protocol-style sessions stepped together (see the module)."""

    backend = "physics"

    def __init__(
        self,
        num_envs: int = 64,
        action_type: str = "discrete",
        t_updates=T_UPDATES,
        trials_per_beetle: int = TRIALS_PER_BEETLE,
        rest_s: float = REST_S,
        population_seed: int = 1,
        population_size: int = 1000,
        max_time_s: float = MAX_TIME_S,
        goal_radius_mm: float = GOAL_RADIUS_MM,
        lookahead_mm: float = LOOKAHEAD_MM,
        decision_clock: str = DEFAULT_DECISION_CLOCK,
        start_heading_sd_deg: float = 20.0,
        reward_weights: RewardWeights | None = None,
        mocap: MocapParams | None = None,
        response_overrides: dict | None = None,
        profile: str = DEFAULT_PROFILE,
        seed: int = 0,
        record: bool = False,
    ):
        check_count("num_envs", num_envs, 1, 100_000)
        self.schedules = [
            ProtocolSchedule(t_updates, trials_per_beetle, rest_s, population_size) for _ in range(num_envs)
        ]
        params, capture = model_params(profile, response_overrides)
        self.task = make_task(
            num_envs,
            self.backend,
            population_seed,
            params,
            record=record,
            action_type=action_type,
            max_time_s=max_time_s,
            goal_radius_mm=goal_radius_mm,
            lookahead_mm=lookahead_mm,
            decision_clock=decision_clock,
            start_heading_sd_deg=start_heading_sd_deg,
            population_size=population_size,
            reward_weights=reward_weights or RewardWeights(),
            mocap=mocap or capture,
        )
        self.render_mode = None
        super().__init__(num_envs, self.task.spec.observation_space, self.task.spec.action_space)
        self.action_type = action_type
        self.t_updates = np.array(self.schedules[0].t_updates)
        self.paths = self.task.paths
        self._seed = seed
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._actions = None

    @property
    def reverse(self) -> np.ndarray:
        return self.task.reverse

    def _next_trials(self, envs) -> None:
        """Reset ``envs`` to their schedules' next trials, together."""
        drawn = [self.schedules[e].next_trial(self._rngs[e]) for e in envs]
        self.task.reset_many(envs, [seed for seed, _ in drawn], [options for _, options in drawn])

    def reset(self):
        seeds = [s if s is not None else self._seed + e for e, s in enumerate(self._seeds)]
        if not self._seeds or all(s is None for s in self._seeds):
            seeds = [self._seed + e for e in range(self.num_envs)]
        for e, seed in enumerate(seeds):
            self._rngs[e], _ = seeding.np_random(seed)
            self.schedules[e].trial = 0
        self._next_trials(np.arange(self.num_envs))
        self._seed += self.num_envs  # a later reset() draws new sessions
        self._reset_seeds()
        return self.task.obs.copy()

    def _decode_batch(self, actions) -> list:
        a = np.asarray(actions)
        k = self.num_envs
        if self.action_type == "discrete":
            a = a.reshape(-1) if a.shape in ((k,), (k, 1)) else a
            if a.shape != (k,):
                raise ValueError(f"discrete actions must be {k} integers, got shape {a.shape}")
        elif a.shape != (k, 2):
            raise ValueError(f"continuous actions must have shape ({k}, 2), got shape {a.shape}")
        return list(a)

    def step_async(self, actions) -> None:
        self._actions = self._decode_batch(actions)

    def step_wait(self):
        obs, rewards, terminated, truncated, infos = self.task.step(np.arange(self.num_envs), self._actions)
        done = terminated | truncated
        ended = np.flatnonzero(done)
        for e in ended:
            info = infos[e]
            info["terminal_observation"] = obs[e].copy()
            info["is_success"] = bool(info["success"])
            info["TimeLimit.truncated"] = bool(truncated[e])
        if len(ended):
            self._next_trials(ended)
        return self.task.obs.copy(), rewards.astype(np.float32), done, infos

    def close(self) -> None:
        walker = getattr(self.task.beetles.body, "walker", None)
        if walker is not None:
            walker.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        return [getattr(self, method_name)(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]


class BatchedReducedEnv(BatchedEnv):
    """``BatchedEnv`` on the reduced backend (planar kinematics in numpy), for training."""

    backend = "reduced"


class BatchedPhysicsEnv(BatchedEnv):
    """``BatchedEnv`` on the physics backend: K MuJoCo bodies, ``mujoco.rollout`` on all cores."""

    backend = "physics"
