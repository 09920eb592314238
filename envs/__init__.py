"""Tasks built on the beetle; installed as ``beetle_sim.envs``.

``BeetleSim/SinePath-v0`` (``sine_path.SinePathEnv``) is registered when ``beetle_sim`` is
imported: ``gymnasium.make("BeetleSim/SinePath-v0", t_update=1.0, action_type="discrete")``.
``session.ProtocolEnv`` runs its trials in the replication protocol's order, for training;
``batched.BatchedReducedEnv`` (imported on its own: it needs stable-baselines3) is the same on
the reduced backend as a vector env of many sessions stepped together.
"""

from beetle_sim.envs.path import Path
from beetle_sim.envs.session import ProtocolEnv
from beetle_sim.envs.sine_path import OBSERVATION, RewardWeights, SinePathEnv

__all__ = ["OBSERVATION", "Path", "ProtocolEnv", "RewardWeights", "SinePathEnv"]
