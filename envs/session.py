"""The sine-path task episode after episode as the replication protocol presents it, for training.

``ProtocolEnv`` is one ``SinePathEnv`` whose trials follow ``ProtocolSchedule``
(``beetle_sim.envs.task``): each beetle runs ``trials_per_beetle`` trials in a row with its
session carried on and a rest before each later trial (attenuation builds up as in the sweep),
the decision interval is drawn from ``t_updates`` each trial and origin and destination swap
between consecutive trials (2.4). Then the next beetle, drawn from the population. A policy
trained here meets the conditions the replication protocol (``beetle-sim evaluate``) will test it
under; train on another population seed than the evaluation's (the default 1 against the
sweep's 0) to test on unseen beetles. The batched shells run the same schedule per env.
"""

from __future__ import annotations

from typing import ClassVar

import gymnasium as gym

from beetle_sim.envs.sine_path import SinePathEnv
from beetle_sim.envs.task import REST_S, T_UPDATES, TRIALS_PER_BEETLE, ProtocolSchedule

PROTOCOL_T_UPDATES = T_UPDATES
PROTOCOL_TRIALS_PER_BEETLE = TRIALS_PER_BEETLE
PROTOCOL_REST_S = REST_S


class ProtocolEnv(gym.Env):
    """Consecutive sine-path trials on a population of beetles, protocol-style (see the module)."""

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        t_updates=T_UPDATES,
        trials_per_beetle: int = TRIALS_PER_BEETLE,
        rest_s: float = REST_S,
        action_type: str = "discrete",
        backend: str = "reduced",
        population_seed: int = 1,
        population_size: int = 1000,
        **env_kwargs,
    ):
        self.schedule = ProtocolSchedule(t_updates, trials_per_beetle, rest_s, population_size)
        self.env = SinePathEnv(
            action_type=action_type,
            backend=backend,
            population_seed=population_seed,
            population_size=population_size,
            **env_kwargs,
        )
        self.beetle = self.env.beetle
        self.action_space, self.observation_space = self.env.action_space, self.env.observation_space

    t_updates = property(lambda self: self.schedule.t_updates)
    trials_per_beetle = property(lambda self: self.schedule.trials_per_beetle)
    rest_s = property(lambda self: self.schedule.rest_s)
    trial = property(lambda self: self.schedule.trial)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options:
            raise ValueError(f"ProtocolEnv.reset takes no options (it runs the protocol), got {sorted(options)}")
        if seed is not None:
            self.schedule.trial = 0
        trial_seed, options = self.schedule.next_trial(self.np_random)
        return self.env.reset(seed=trial_seed, options=options)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            info["is_success"] = bool(info["success"])  # what stable-baselines3's evaluation logs
        return obs, reward, terminated, truncated, info

    @property
    def path(self):
        return self.env.path
