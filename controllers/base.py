"""The controller protocol: decisions from the env's observation only, no physics."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from beetle_sim.envs.sine_path import CONTINUOUS_DEADZONE, OBS_INDEX, OBSERVATION
from beetle_sim.stimuli import ANTENNA_FREQUENCY_RANGE_HZ

_SCALE = np.array([scale for _, _, scale in OBSERVATION])


class Controller(Protocol):
    """Maps observations of ``BeetleSim/SinePath-v0`` (continuous action space) to actions."""

    name: str
    action_type: str
    """The env action space it acts in: "continuous" (turn, thrust) or "discrete" (16 actions)."""

    def reset(self) -> None: ...

    def act(self, observation: np.ndarray) -> np.ndarray: ...


def pose_from_observation(observation: np.ndarray) -> tuple[float, float, float]:
    """Filtered position (mm) and heading (rad) from an observation (undoing its scaling)."""
    x, y, heading = poses_from_observations(np.asarray(observation)[None, :])
    return float(x[0]), float(y[0]), float(heading[0])


def poses_from_observations(observations: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``pose_from_observation`` of each row of ``observations`` (n, obs): x, y, heading (n)."""
    values = np.asarray(observations, dtype=float) * _SCALE
    heading = np.arctan2(values[:, OBS_INDEX["sin_heading"]], values[:, OBS_INDEX["cos_heading"]])
    return values[:, OBS_INDEX["x"]], values[:, OBS_INDEX["y"]], heading


def antenna_action(turn_left: bool, frequency_hz: float) -> np.ndarray:
    """Continuous action that stimulates the antenna turning the beetle left or right."""
    low, high = ANTENNA_FREQUENCY_RANGE_HZ
    f = min(max(float(frequency_hz), low), high)
    magnitude = CONTINUOUS_DEADZONE + (1.0 - CONTINUOUS_DEADZONE) * (f - low) / (high - low)
    # A left turn needs the right antenna; the env maps turn > 0 to exactly that.
    return np.array([magnitude if turn_left else -magnitude, 0.0], dtype=np.float32)


ELYTRA_ACTION = np.array([0.0, 1.0], dtype=np.float32)
NO_ACTION = np.array([0.0, 0.0], dtype=np.float32)
