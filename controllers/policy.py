"""A trained stable-baselines3 policy as a controller, and the checks before loading one.

A stable-baselines3 archive is a zip whose ``data`` entry holds cloudpickled Python objects
(spaces, the policy class, schedules, buffers), and unpickling runs whatever code the file's
author put there. ``load_policy`` unpickles none of them: every ``:serialized:`` entry of ``data``
gets a replacement built here (the task's spaces, the algorithm's own ``MlpPolicy`` class and
buffer class, constant schedules, empty episode buffers) through stable-baselines3's
``custom_objects``, an entry it has no replacement for is refused, and the network weights are
read by stable-baselines3 with ``torch.load(weights_only=True)``. What a file still decides is
the weights, the network sizes and the plain JSON settings; prefer files from a source you trust.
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
_CONSTANT_SCHEDULES = ("learning_rate", "lr_schedule", "clip_range", "clip_range_vf", "exploration_schedule")
_EMPTY = ("_last_obs", "_last_original_obs", "_last_episode_starts", "action_noise")
"""Training state acting never reads: loaded as None."""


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
    custom = _replacements(path, meta)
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


def _replacements(path: str | Path, meta: dict) -> dict:
    """A replacement for every pickled entry of the archive's ``data``, so none is unpickled."""
    from collections import deque

    from stable_baselines3.common.buffers import ReplayBuffer, RolloutBuffer
    from stable_baselines3.common.type_aliases import TrainFreq, TrainFrequencyUnit

    from beetle_sim.envs.task import TaskSpec

    with zipfile.ZipFile(path) as archive:
        data = json.loads(archive.read("data"))
    pickled = sorted(k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v)
    action_type = meta.get("action_type") or _action_type_of(data.get("action_space"))
    if action_type not in ("discrete", "continuous"):
        raise ValueError(f"policy file {path}: action space must be Discrete(16) or Box(2) of the task")
    spec = TaskSpec(action_type=action_type)
    known = {
        "observation_space": spec.observation_space,
        "action_space": spec.action_space,
        "policy_class": algorithm_class(meta["algo"]).policy_aliases["MlpPolicy"],
        "rollout_buffer_class": RolloutBuffer,
        "replay_buffer_class": ReplayBuffer,
        "ep_info_buffer": deque(maxlen=100),
        "ep_success_buffer": deque(maxlen=100),
        **dict.fromkeys(_CONSTANT_SCHEDULES, _constant_zero),
        **dict.fromkeys(_EMPTY),
        "learning_rate": 0.0,
        "train_freq": TrainFreq(1, TrainFrequencyUnit.STEP),  # training state: acting never reads it
    }
    if "policy_kwargs" in pickled:
        known["policy_kwargs"] = _policy_kwargs(path, data["policy_kwargs"])
    unknown = [k for k in pickled if k not in known]
    if unknown:
        raise ValueError(
            f"policy file {path}: pickled entries {', '.join(unknown)} in 'data' would run code on loading; "
            "refused (beetle-sim loads no pickled object)"
        )
    return {k: known[k] for k in pickled}


def _policy_kwargs(path, stored: dict) -> dict:
    """The policy's keyword arguments rebuilt from the readable copy SB3 stores beside the pickle:
    plain JSON values, and classes only from a short list of torch's, by name."""
    import torch

    classes = {
        "<class 'torch.optim.adam.Adam'>": torch.optim.Adam,
        "<class 'torch.optim.rmsprop.RMSprop'>": torch.optim.RMSprop,
        "<class 'torch.nn.modules.activation.Tanh'>": torch.nn.Tanh,
        "<class 'torch.nn.modules.activation.ReLU'>": torch.nn.ReLU,
    }
    out = {}
    for key, value in stored.items():
        if key in (":type:", ":serialized:"):
            continue
        if key in ("optimizer_class", "activation_fn"):
            if value not in classes:
                raise ValueError(f"policy file {path}: policy_kwargs {key} {value} is not one beetle-sim loads")
            out[key] = classes[value]
        elif isinstance(value, str) and value.startswith("<"):
            raise ValueError(f"policy file {path}: policy_kwargs {key} holds an object ({value}); refused")
        else:
            out[key] = value
    return out


def _action_type_of(space: dict | None) -> str | None:
    """The task's action type from a pickled space's readable fields (its ``:type:`` and size)."""
    if not isinstance(space, dict):
        return None
    kind = str(space.get(":type:", ""))
    if "Discrete" in kind and str(space.get("n")) == str(2 + 2 * len(DISCRETE_FREQUENCIES_HZ)):
        return "discrete"
    if "Box" in kind and list(space.get("_shape", [])) == [2]:
        return "continuous"
    return None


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
