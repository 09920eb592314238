"""beetle-sim: a MuJoCo simulator of the cyborg darkling beetle *Zophobas morio*.

Layers, each importing only those before it: body model (``anatomy``, ``body``,
``kinematics``) -> gait (``gait``, ``walker``) -> stimulus response (``stimuli``, ``response``,
``drive_map``, ``beetle``, fitted by ``fit`` to Table S1) -> tasks (``beetle_sim.envs``) -> controllers
(``beetle_sim.controllers``) -> experiments (``beetle_sim.experiments``).
"""

import os

# Headless by default: mujoco picks its GL backend when first imported, so this comes first.
# A display-backed choice (MUJOCO_GL=glfw) set by the user is kept.
os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium

from beetle_sim.anatomy import Anatomy, LegGeometry, Payload
from beetle_sim.beetle import Beetle, Motion
from beetle_sim.body import Arena, SimOptions, build_beetle_spec, build_scene_spec
from beetle_sim.gait import CPG, Drive, GaitParams
from beetle_sim.response import BeetleTraits, ResponseParams, SessionState, draw_traits, load_response_params
from beetle_sim.stimuli import AntennaStimulus, ElytraStimulus, Side
from beetle_sim.walker import Pose, Walker, summarize

__version__ = "0.1.0"

# Registered by name only: the task layer is imported when an env is made, not here.
# Registered in the continuous action space, the paper's controller's (any 10-40 Hz, whole hertz
# included): `gym.make("BeetleSim/SinePath-v0")` and `PController` work together as they come.
# `SinePathEnv()` itself, and the RL tools, default to the discrete space (16 actions).
gymnasium.register(
    id="BeetleSim/SinePath-v0",
    entry_point="beetle_sim.envs.sine_path:SinePathEnv",
    kwargs={"action_type": "continuous"},
)

__all__ = [
    "CPG",
    "Anatomy",
    "AntennaStimulus",
    "Arena",
    "Beetle",
    "BeetleTraits",
    "Drive",
    "ElytraStimulus",
    "GaitParams",
    "LegGeometry",
    "Motion",
    "Payload",
    "Pose",
    "ResponseParams",
    "SessionState",
    "Side",
    "SimOptions",
    "Walker",
    "__version__",
    "build_beetle_spec",
    "build_scene_spec",
    "draw_traits",
    "load_response_params",
    "summarize",
]
