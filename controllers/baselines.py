"""Baselines beside the paper's controller: the fixed-stimulus practice of earlier work, no
stimulation at all, and random stimulation."""

from __future__ import annotations

import numpy as np

from beetle_sim.controllers.base import NO_ACTION, antenna_action
from beetle_sim.controllers.pcontroller import PController
from beetle_sim.envs.path import Path
from beetle_sim.validation import check_range


class FixedStimulusController(PController):
    """The same command logic as the P-controller, but one fixed antenna frequency: the
    "effective stimulus" of earlier work (Latif & Bozkurt 2012; Whitmire et al. 2013)."""

    def __init__(self, path: Path, frequency_hz: float = 25.0, **kwargs):
        super().__init__(path, name=kwargs.pop("name", "fixed"), **kwargs)
        self.fixed_hz = check_range("FixedStimulusController.frequency_hz", frequency_hz, 10.0, 40.0)

    def frequency(self, theta_deg: float) -> float:
        return self.fixed_hz


class NoStimulation:
    """Never stimulates: the beetle walks on its own."""

    name = "none"
    action_type = "continuous"

    def reset(self) -> None:
        pass

    def act(self, observation: np.ndarray) -> np.ndarray:
        return NO_ACTION.copy()


class RandomController:
    """Each decision uniformly among none, elytra, and either antenna at a random whole-hertz
    frequency; seeded, so runs reproduce."""

    name = "random"
    action_type = "continuous"

    def __init__(self, seed: int = 0):
        self.seed = seed
        self.reset()

    def reset(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    def act(self, observation: np.ndarray) -> np.ndarray:
        choice = int(self.rng.integers(4))
        if choice == 0:
            return NO_ACTION.copy()
        if choice == 1:
            return np.array([0.0, 1.0], dtype=np.float32)
        return antenna_action(turn_left=choice == 2, frequency_hz=float(self.rng.integers(10, 41)))
