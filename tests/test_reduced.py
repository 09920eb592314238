"""The reduced backend (planar kinematics) against the physics, on the same beetles and seeds."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import beetle_sim  # noqa: F401
from beetle_sim.controllers import PController
from beetle_sim.envs import SinePathEnv
from beetle_sim.executor import Executor


def _trials(backend: str, n: int = 6) -> list[tuple[bool, float]]:
    env = SinePathEnv(t_update=1.0, action_type="continuous", backend=backend)
    out = []
    for k in range(n):
        obs, _ = env.reset(seed=k, options={"beetle_id": k})
        controller = PController(env.path, kp=0.5)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(controller.act(obs))
            done = terminated or truncated
        out.append((info["success"], env.path.area_between(info["trajectory"][:, 1:3]) / env.path.length_mm))
    return out


def test_reduced_backend_agrees_with_physics_for_the_p_controller():
    """Stated tolerance: successes within 2 of 6 trials, mean tracking error within 40 %."""
    physics, reduced = _trials("physics"), _trials("reduced")
    assert abs(sum(s for s, _ in physics) - sum(s for s, _ in reduced)) <= 2
    ratio = np.mean([e for _, e in reduced]) / np.mean([e for _, e in physics])
    assert 0.6 <= ratio <= 1.4, ratio


def test_reduced_backend_follows_gymnasium_conventions():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(gym.make("BeetleSim/SinePath-v0", backend="reduced").unwrapped, skip_render_check=True)
    with pytest.raises(ValueError, match="backend must be 'physics' or 'reduced'"):
        SinePathEnv(backend="toy")
    with pytest.raises(ValueError, match="render_mode needs the physics backend"):
        SinePathEnv(backend="reduced", render_mode="rgb_array")


def test_reduced_backend_reproduces_the_physics_table_s1():
    """The paper's N = 16 beetles on both backends, same seeds. Stated tolerance at this sample:
    every cell's mean within 3.0 deg (the backends draw their free-walking noise on different
    steps, ~1.2 deg of sampling error on a difference), their mean |difference| within 2.0 deg,
    SDs within 35 %, elytra gain within 20 %. ``beetle-sim validate-reduced`` runs 100 beetles."""
    from beetle_sim.experiments.validate import characterization_checks, characterize

    physics, reduced = characterize("physics", 16, 0, Executor()), characterize("reduced", 16, 0, Executor())
    checks = characterization_checks(physics, reduced)
    means = [c for c in checks if "mean" in c["check"]]
    deltas = [abs(c["reduced"] - c["physics"]) for c in means]
    assert max(deltas) <= 3.0 and np.mean(deltas) <= 2.0, deltas
    assert all(c["holds"] for c in checks if "SD" in c["check"] or "elytra" in c["check"])
