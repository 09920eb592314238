"""A trained stable-baselines3 policy as a controller, and the checks before loading one.

Only load policy files you trust. A stable-baselines3 archive is a zip whose ``data`` entry holds
cloudpickled Python objects, and unpickling runs whatever code the file's author put there.
``load_policy`` refuses anything that is not such an archive before stable-baselines3 reads it,
and replaces the pickled learning-rate and exploration schedules (which acting never needs) with
constants, but the policy class itself is still unpickled: the archive must come from a source
you would run code from (your own ``beetle-sim train``, or ``assets/policies`` of this project).
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path

import numpy as np

from beetle_sim.envs.sine_path import DISCRETE_FREQUENCIES_HZ, OBSERVATION

ALGORITHMS = ("ppo", "a2c", "sac", "dqn")
META_ENTRY = "beetle_sim.json"
"""An extra archive entry ``beetle-sim train`` adds: algorithm, action space, observation names.
stable-baselines3 ignores entries that are not ``data`` or ``*.pth``."""
_CONSTANT_SCHEDULES = ("learning_rate", "lr_schedule", "clip_range", "exploration_schedule")


def algorithm_class(name: str):
    """The stable-baselines3 class of an algorithm name."""
    import stable_baselines3 as sb3

    classes = {"ppo": sb3.PPO, "a2c": sb3.A2C, "sac": sb3.SAC, "dqn": sb3.DQN}
    if name not in classes:
        raise ValueError(f"algorithm must be one of {', '.join(ALGORITHMS)}, got {name!r}")
    return classes[name]


def file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def inspect_archive(path: str | Path) -> dict:
    """What a policy archive says of itself, without unpickling anything; a clear error if it is
    not a stable-baselines3 archive."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"policy file {path} does not exist")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"policy file {path} is not a stable-baselines3 archive (not a zip file)")
    with zipfile.ZipFile(path) as archive:
        names = set(archive.namelist())
        missing = {"data", "policy.pth"} - names
        if missing:
            raise ValueError(
                f"policy file {path} is not a stable-baselines3 archive (no {', '.join(sorted(missing))} entry)"
            )
        try:
            data = json.loads(archive.read("data"))
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise ValueError(f"policy file {path} is not a stable-baselines3 archive (corrupt 'data': {err})") from err
        meta = json.loads(archive.read(META_ENTRY)) if META_ENTRY in names else {}
    algo = meta.get("algo") or _guess_algorithm(data)
    if algo not in ALGORITHMS:
        raise ValueError(f"policy file {path}: algorithm must be one of {', '.join(ALGORITHMS)}, got {algo!r}")
    return {"algo": algo, **meta}


def _guess_algorithm(data: dict) -> str | None:
    """The algorithm of an archive saved without ``beetle-sim train``'s entry, from its fields."""
    for key, algo in (("exploration_fraction", "dqn"), ("target_entropy", "sac"), ("clip_range", "ppo")):
        if key in data:
            return algo
    return "a2c" if "gae_lambda" in data else None


def load_policy(path: str | Path, expected_sha256: str = ""):
    """A stable-baselines3 model from a trusted archive, checked against the sine-path task's spaces.

    Returns ``(model, action_type, meta)``.
    """
    import gymnasium as gym

    meta = inspect_archive(path)
    if expected_sha256 and file_sha256(path) != expected_sha256:
        raise ValueError(f"policy file {path} changed since this run started (sha256 differs); use another --out")
    custom = dict.fromkeys(_CONSTANT_SCHEDULES, _constant_zero)
    custom["learning_rate"] = 0.0
    model = algorithm_class(meta["algo"]).load(str(path), device="cpu", custom_objects=custom)
    if model.observation_space.shape != (len(OBSERVATION),):
        raise ValueError(
            f"policy file {path}: observation shape must be ({len(OBSERVATION)},) (BeetleSim/SinePath-v0), "
            f"got {model.observation_space.shape}"
        )
    space = model.action_space
    if isinstance(space, gym.spaces.Discrete) and space.n == 2 + 2 * len(DISCRETE_FREQUENCIES_HZ):
        action_type = "discrete"
    elif isinstance(space, gym.spaces.Box) and space.shape == (2,):
        action_type = "continuous"
    else:
        raise ValueError(f"policy file {path}: action space must be Discrete(16) or Box(2) of the task, got {space}")
    return model, action_type, meta


def _constant_zero(_progress: float) -> float:
    return 0.0


class PolicyController:
    """Acts with a trained policy (deterministically by default) from the env's observation."""

    def __init__(self, path: str | Path, deterministic: bool = True, expected_sha256: str = ""):
        self.model, self.action_type, self.meta = load_policy(path, expected_sha256)
        self.name = f"policy:{Path(path).name}"
        self.deterministic = deterministic

    def reset(self) -> None:
        """Nothing to forget: the policies here are feed-forward."""

    def act(self, observation: np.ndarray):
        action, _ = self.model.predict(np.asarray(observation, dtype=np.float32), deterministic=self.deterministic)
        return int(action) if self.action_type == "discrete" else np.asarray(action, dtype=np.float32)

    def act_many(self, observations: np.ndarray) -> list:
        """Actions for a batch of observations (n, obs), in one forward pass."""
        actions, _ = self.model.predict(np.asarray(observations, dtype=np.float32), deterministic=self.deterministic)
        if self.action_type == "discrete":
            return [int(a) for a in np.asarray(actions).reshape(-1)]
        return list(np.asarray(actions, dtype=np.float32).reshape(len(observations), -1))
