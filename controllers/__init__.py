"""Decision rules mapping observations to stimuli; installed as ``beetle_sim.controllers``.

The hand-written ones act through the env's continuous action space (turn, thrust), which
carries any 10-40 Hz frequency exactly; a trained policy (``policy``) acts in the space it was
trained in.
"""

from beetle_sim.controllers.base import Controller, pose_from_observation
from beetle_sim.controllers.baselines import FixedStimulusController, NoStimulation, RandomController
from beetle_sim.controllers.pcontroller import PController, act_many, carrot

CONTROLLERS = ("pcontroller", "fixed", "none", "random", "policy")


def make_controller(name: str, path, kp: float = 0.5, seed: int = 0, **kwargs) -> Controller:
    """A controller by name, for the command line and the sweep."""
    if name == "pcontroller":
        return PController(path, kp=kp, **kwargs)
    if name == "fixed":
        return FixedStimulusController(path, **kwargs)
    if name == "none":
        return NoStimulation()
    if name == "random":
        return RandomController(seed)
    if name == "policy":
        if "policy" not in kwargs:
            raise ValueError("the 'policy' controller needs a policy file (policy=PATH)")
        from beetle_sim.controllers.policy import PolicyController

        return PolicyController(kwargs["policy"])
    raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {name!r}")


__all__ = [
    "CONTROLLERS",
    "Controller",
    "FixedStimulusController",
    "NoStimulation",
    "PController",
    "RandomController",
    "act_many",
    "carrot",
    "make_controller",
    "pose_from_observation",
]
