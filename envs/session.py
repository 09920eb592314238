"""The sine-path task episode after episode as the replication protocol presents it, for training.

``ProtocolEnv`` wraps one ``SinePathEnv`` per (t_update, direction), all on one simulated beetle:
each beetle runs ``trials_per_beetle`` trials in a row with its session carried on and a rest
before each later trial (attenuation builds up as in the sweep), the decision interval is drawn
from ``t_updates`` each trial and origin and destination swap between consecutive trials (2.4).
Then the next beetle, drawn from the population. A policy trained here meets the conditions the
replication protocol (``beetle-sim evaluate``) will test it under; train on another population
seed than the evaluation's (the default 1 against the sweep's 0) to test on unseen beetles.
"""

from __future__ import annotations

from typing import ClassVar

import gymnasium as gym
import numpy as np

from beetle_sim.beetle import make_beetle
from beetle_sim.envs.sine_path import SinePathEnv
from beetle_sim.validation import check_range

PROTOCOL_T_UPDATES = (1.0, 1.5, 2.0)
"""The paper's decision intervals (2.4)."""
PROTOCOL_TRIALS_PER_BEETLE = 12
PROTOCOL_REST_S = 300.0
"""Rest after each trial (2.4)."""


class ProtocolEnv(gym.Env):
    """Consecutive sine-path trials on a population of beetles, protocol-style (see the module)."""

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        t_updates=PROTOCOL_T_UPDATES,
        trials_per_beetle: int = PROTOCOL_TRIALS_PER_BEETLE,
        rest_s: float = PROTOCOL_REST_S,
        action_type: str = "discrete",
        backend: str = "reduced",
        population_seed: int = 1,
        population_size: int = 1000,
        **env_kwargs,
    ):
        t_updates = tuple(float(t) for t in np.atleast_1d(t_updates))
        if not t_updates:
            raise ValueError("t_updates must hold at least one decision interval")
        for t in t_updates:
            check_range("t_updates", t, 0.5, 60)
        if isinstance(trials_per_beetle, bool) or not isinstance(trials_per_beetle, int) or trials_per_beetle < 1:
            raise ValueError(f"trials_per_beetle must be an integer >= 1, got {trials_per_beetle!r}")
        check_range("rest_s", rest_s, 0.0, 86_400.0)
        if isinstance(population_size, bool) or not isinstance(population_size, int) or population_size < 1:
            raise ValueError(f"population_size must be an integer >= 1, got {population_size!r}")
        self.t_updates, self.trials_per_beetle, self.rest_s = t_updates, trials_per_beetle, float(rest_s)
        self.population_size = population_size
        self.beetle = make_beetle(backend, population_seed)
        self.envs = {
            (t, reverse): SinePathEnv(
                t_update=t,
                action_type=action_type,
                reverse=reverse,
                backend=backend,
                beetle=self.beetle,
                population_seed=population_seed,
                **env_kwargs,
            )
            for t in t_updates
            for reverse in (False, True)
        }
        first = self.envs[(t_updates[0], False)]
        self.action_space, self.observation_space = first.action_space, first.observation_space
        self.env = first
        self.trial = 0
        self._beetle_id = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options:
            raise ValueError(f"ProtocolEnv.reset takes no options (it runs the protocol), got {sorted(options)}")
        rng = self.np_random
        if seed is not None:
            self.trial = 0
        index = self.trial % self.trials_per_beetle  # this beetle's trial, as in the protocol's design
        first = index == 0
        if first:
            self._beetle_id = int(rng.integers(self.population_size))
        t_update = self.t_updates[int(rng.integers(len(self.t_updates)))]
        self.env = self.envs[(t_update, bool(index % 2))]
        self.trial += 1
        options = {"beetle_id": self._beetle_id, "new_session": first, "rest_s": 0.0 if first else self.rest_s}
        obs, info = self.env.reset(seed=int(rng.integers(2**31)), options=options)
        return obs, {**info, "t_update": t_update}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["t_update"] = self.env.t_update
        if terminated or truncated:
            info["is_success"] = bool(info["success"])  # what stable-baselines3's evaluation logs
        return obs, reward, terminated, truncated, info

    @property
    def path(self):
        return self.env.path
