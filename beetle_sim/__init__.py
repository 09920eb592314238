"""beetle-sim: a MuJoCo simulator of the cyborg darkling beetle *Zophobas morio*.

Layers, each importing only those before it: body model (``anatomy``, ``body``,
``kinematics``) -> gait (``gait``, ``walker``) -> tasks (``beetle_sim.envs``) -> controllers
(``beetle_sim.controllers``) -> experiments (``beetle_sim.experiments``).
"""

from beetle_sim.anatomy import Anatomy, LegGeometry, Payload
from beetle_sim.body import Arena, SimOptions, build_beetle_spec, build_scene_spec
from beetle_sim.gait import CPG, Drive, GaitParams
from beetle_sim.walker import Pose, Walker, summarize

__version__ = "0.1.0"

__all__ = [
    "CPG",
    "Anatomy",
    "Arena",
    "Drive",
    "GaitParams",
    "LegGeometry",
    "Payload",
    "Pose",
    "SimOptions",
    "Walker",
    "__version__",
    "build_beetle_spec",
    "build_scene_spec",
    "summarize",
]
