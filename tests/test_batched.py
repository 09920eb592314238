"""The batched reduced backend against the single reduced env it vectorises."""

import numpy as np
import pytest

from beetle_sim.controllers import PController
from beetle_sim.envs.batched import BatchedReducedEnv, NearProjector
from beetle_sim.envs.path import Path
from beetle_sim.envs.session import ProtocolEnv


def test_the_tree_projection_equals_the_brute_force_one():
    path = Path.sine()
    rng = np.random.default_rng(0)
    points = path.point_at(rng.uniform(0, path.length_mm, 5000)) + rng.normal(0, 60, (5000, 2))
    points = np.concatenate([points, rng.uniform([-600, -300], [600, 300], (5000, 2))])
    exact, near = path.project(points), NearProjector(path).project(points)
    np.testing.assert_allclose(near[0], exact[0], atol=1e-9)  # arc length
    np.testing.assert_allclose(near[1], exact[1], atol=1e-9)  # lateral offset


def _scalar_episodes(n: int, seed: int) -> list[dict]:
    env = ProtocolEnv(action_type="continuous")
    out = []
    obs, _ = env.reset(seed=seed)
    for _ in range(n):
        controller = PController(env.path, kp=0.5)
        done, stimuli, total = False, 0, 0.0
        while not done:
            action = controller.act(obs)
            obs, reward, terminated, truncated, info = env.step(action)
            stimuli += info["stimulus"]["kind"] != "none"
            total += reward
            done = terminated or truncated
        out.append({"success": info["success"], "time": info["navigation_time_s"], "stimuli": stimuli, "reward": total})
        obs, _ = env.reset()
    return out


def _batched_episodes(n: int, seed: int, envs: int = 32) -> list[dict]:
    env = BatchedReducedEnv(num_envs=envs, action_type="continuous", seed=seed)
    obs = env.reset()
    controllers = [PController(env.paths[int(r)], kp=0.5) for r in env.reverse]
    stimuli, totals, out = np.zeros(envs), np.zeros(envs), []
    while len(out) < n:
        actions = np.stack([c.act(o) for c, o in zip(controllers, obs, strict=True)])
        stimuli += np.abs(actions[:, 0]) >= 0.1
        stimuli += (np.abs(actions[:, 0]) < 0.1) & (actions[:, 1] > 0)
        obs, rewards, dones, infos = env.step(actions)
        totals += rewards
        for e in np.flatnonzero(dones):
            out.append(
                {
                    "success": infos[e]["is_success"],
                    "time": infos[e]["navigation_time_s"],
                    "stimuli": stimuli[e],
                    "reward": totals[e],
                }
            )
            stimuli[e], totals[e] = 0, 0.0
            controllers[e] = PController(env.paths[int(env.reverse[e])], kp=0.5)
    return out[:n]


def test_batched_env_agrees_with_the_single_env_under_the_p_controller():
    """Stated tolerance, on 120 protocol trials each: success rate within 10 points; mean
    navigation time, stimuli and return within 10 % (sampling error alone is ~3-4 %)."""
    scalar, batched = _scalar_episodes(120, seed=0), _batched_episodes(120, seed=0)
    for key, tolerance in (("time", 0.10), ("stimuli", 0.10), ("reward", 0.10)):
        a, b = np.mean([e[key] for e in scalar]), np.mean([e[key] for e in batched])
        assert abs(b / a - 1) <= tolerance, (key, a, b)
    a, b = np.mean([e["success"] for e in scalar]), np.mean([e["success"] for e in batched])
    assert abs(a - b) <= 0.10, (a, b)


def test_batched_env_answers_an_antenna_stimulus_like_the_single_env():
    """Heading change over the 1 s after a right-antenna 40 Hz stimulus (a left turn)."""
    k = 128
    env = BatchedReducedEnv(num_envs=k, t_updates=(1.0,), seed=1)
    env.reset()
    env.step(np.zeros(k, int))
    before = env.pose[:, 2].copy()
    env.step(np.full(k, 15))  # right antenna, 40 Hz
    batched = np.degrees(env.pose[:, 2] - before)

    scalar_env = ProtocolEnv(t_updates=(1.0,))
    scalar = []
    scalar_env.reset(seed=1)
    for _ in range(k):
        _, _, _, _, info = scalar_env.step(0)
        h0 = info["true_pose"][2]
        _, _, _, _, info = scalar_env.step(15)
        scalar.append(np.degrees(np.angle(np.exp(1j * (info["true_pose"][2] - h0)))))
        scalar_env.reset()
    a, b = np.mean(scalar), np.mean(batched)
    assert a > 15 and abs(b - a) <= 0.15 * a, (a, b)


def test_batched_env_checks_actions_and_returns_vec_env_shapes():
    env = BatchedReducedEnv(num_envs=4, seed=0)
    obs = env.reset()
    assert obs.shape == (4, 19) and obs.dtype == np.float32
    obs, rewards, dones, infos = env.step(np.array([0, 1, 2, 15]))
    assert rewards.shape == (4,) and dones.shape == (4,) and len(infos) == 4
    assert np.all(np.abs(obs) <= 10) and np.all(np.isfinite(rewards))
    with pytest.raises(ValueError, match="discrete actions must be in \\[0, 15\\]"):
        env.step(np.array([0, 1, 2, 16]))
    with pytest.raises(ValueError, match="discrete actions must be 4 integers"):
        env.step(np.zeros(3, int))
    cont = BatchedReducedEnv(num_envs=2, action_type="continuous", seed=0)
    cont.reset()
    with pytest.raises(ValueError, match="continuous actions must be finite"):
        cont.step(np.array([[0.0, np.nan], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="num_envs must be an integer"):
        BatchedReducedEnv(num_envs=0)


def test_batched_env_is_deterministic_per_seed():
    runs = []
    for _ in range(2):
        env = BatchedReducedEnv(num_envs=8, seed=5)
        env.reset()
        rng = np.random.default_rng(0)
        rewards = [env.step(rng.integers(16, size=8))[1] for _ in range(60)]
        runs.append(np.array(rewards))
    np.testing.assert_array_equal(runs[0], runs[1])
