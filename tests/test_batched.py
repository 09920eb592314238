"""The batched shells run the same task code as the single envs: exact equality, not statistics."""

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from beetle_sim.controllers import PController
from beetle_sim.envs.batched import BatchedPhysicsEnv, BatchedReducedEnv
from beetle_sim.envs.path import Path
from beetle_sim.envs.session import ProtocolEnv


def _brute_force(path: Path, points: np.ndarray):
    """Every point against every segment, the textbook way (the pruning's reference)."""
    rel = points[:, None, :] - path._start[None]
    t = np.clip(np.einsum("nkd,kd->nk", rel, path._seg) / path._seg_len**2, 0.0, 1.0)
    offset = rel - t[..., None] * path._seg[None]
    dist = np.hypot(offset[..., 0], offset[..., 1])
    k = np.argmin(dist, axis=1)
    rows = np.arange(len(points))
    return path._cum[k] + t[rows, k] * path._seg_len[k], dist[rows, k]


@pytest.mark.parametrize("path", [Path.sine(), Path([[-500, -250], [0, 200], [10, 200], [500, -250]])])
def test_the_pruned_projection_equals_the_brute_force_one_everywhere(path):
    rng = np.random.default_rng(0)
    near = path.point_at(rng.uniform(0, path.length_mm, 5000)) + rng.normal(0, 60, (5000, 2))
    anywhere = rng.uniform([-600, -300], [600, 300], (5000, 2))
    for points in (near, anywhere, path.points, path._start + 0.5 * path._seg, anywhere[:7]):
        arc, lateral, _ = path.project(points)
        arc_ref, dist_ref = _brute_force(path, points)
        np.testing.assert_allclose(arc, arc_ref, atol=1e-9)
        np.testing.assert_allclose(np.abs(lateral), dist_ref, atol=1e-9)


@pytest.mark.parametrize("path", [Path.sine(), Path.sine().reversed(), Path([[-500, -250], [0, 200], [500, -250]])])
def test_a_points_projection_is_the_same_bits_whatever_batch_it_comes_in(path):
    """Large batches go through the candidate grid, middling ones the k-d tree, a few points
    brute force: each point's arc, offset and tangent must not depend on which."""
    rng = np.random.default_rng(1)
    near = path.point_at(rng.uniform(0, path.length_mm, 3000)) + rng.normal(0, 20, (3000, 2))
    floor = rng.uniform([-650, -350], [650, 350], (3000, 2))
    beyond = rng.uniform(-2000, 2000, (200, 2))  # mostly outside the grid: the tree's fallback
    points = rng.permutation(np.concatenate([near, floor, beyond, path.points]))
    together = path.project(points)
    chunked = [path.project(c) for c in np.array_split(points, 80)]
    singles = [path.project(points[i : i + 1]) for i in range(600)]
    in_chunks = [np.concatenate(parts) for parts in zip(*chunked, strict=True)]
    alone = [np.concatenate(parts) for parts in zip(*singles, strict=True)]
    for mine, chunked, single in zip(together, in_chunks, alone, strict=True):
        np.testing.assert_array_equal(mine, chunked)
        np.testing.assert_array_equal(mine[:600], single)


def _compare(batched, singles, steps: int, actions, atol: float = 0.0) -> dict:
    """Step a K-env shell and K ProtocolEnvs with the same actions; every observation, reward,
    reward term and info the two share must agree. Returns counts of what was compared."""
    seen = {"steps": 0, "episodes": 0, "stimuli": 0}
    bobs = batched.reset()
    obs = np.stack([env.reset(seed=batched._seed - batched.num_envs + k)[0] for k, env in enumerate(singles)])
    np.testing.assert_allclose(bobs, obs, atol=atol, rtol=0)
    for step in range(steps):
        acts = actions(step, obs)
        bobs, brew, bdone, binfos = batched.step(acts)
        for k, env in enumerate(singles):
            o, r, te, tr, info = env.step(acts[k])
            b = binfos[k]
            assert bool(te or tr) == bool(bdone[k]), (step, k)
            np.testing.assert_allclose(np.float32(r), brew[k], atol=atol * 10, rtol=0)
            for name, value in info["reward_terms"].items():
                np.testing.assert_allclose(value, b["reward_terms"][name], atol=atol * 10, rtol=0, err_msg=name)
            for key in ("lost_frame_fraction", "beetle_id", "t_update", "unstable", "stimulus"):
                assert info[key] == b[key], (step, k, key)
            np.testing.assert_allclose(info["time_s"], b["time_s"], atol=1e-9)
            np.testing.assert_allclose(info["true_pose"], b["true_pose"], atol=atol * 100, rtol=0)
            seen["stimuli"] += info["stimulus"]["kind"] != "none"
            if te or tr:
                assert info["outcome"] == b["outcome"] and info["success"] == b["is_success"]
                np.testing.assert_allclose(o, b["terminal_observation"], atol=atol, rtol=0)
                o, _ = env.reset()
                seen["episodes"] += 1
            np.testing.assert_allclose(o, bobs[k], atol=atol, rtol=0)
            obs[k] = o
        seen["steps"] += 1
    return seen


def _random_discrete(k: int, seed: int):
    rng = np.random.default_rng(seed)
    return lambda step, obs: rng.integers(0, 16, k)


def test_one_batched_reduced_env_is_the_protocol_env_step_for_step():
    """K = 1 against ProtocolEnv(backend="reduced"), same seed, under the P-controller: equal
    observations, rewards, reward terms and infos, across several episodes and resets."""
    batched = BatchedReducedEnv(num_envs=1, action_type="continuous", seed=7)
    single = ProtocolEnv(action_type="continuous", backend="reduced")
    state = {"controller": None, "path": None}

    def act(step, obs):
        path = single.path
        if state["path"] is not path or step == 0:
            state["controller"], state["path"] = PController(path, kp=0.5), path
        return state["controller"].act(obs[0])[None]

    seen = _compare(batched, [single], 300, act)
    assert seen["episodes"] >= 4 and seen["stimuli"] > 50, seen


def test_a_reduced_batch_equals_its_envs_run_alone():
    """Batch invariance: a K = 8 batch equals 8 single envs with the seeds seed + e."""
    k = 8
    seen = _compare(
        BatchedReducedEnv(num_envs=k, seed=3),
        [ProtocolEnv(backend="reduced") for _ in range(k)],
        150,
        _random_discrete(k, 0),
    )
    assert seen["episodes"] >= 8, seen


def test_the_batched_physics_env_equals_the_physics_env():
    """K = 3 MuJoCo bodies stepped together on all cores equal three physics envs alone."""
    k = 3
    seen = _compare(
        BatchedPhysicsEnv(num_envs=k, seed=11, t_updates=(1.0, 2.0)),
        [ProtocolEnv(backend="physics", t_updates=(1.0, 2.0)) for _ in range(k)],
        12,
        _random_discrete(k, 1),
    )
    assert seen["stimuli"] > 10, seen


def test_protocol_env_passes_gymnasiums_checker():
    check_env(ProtocolEnv(backend="reduced"), skip_render_check=True)


def test_batched_env_checks_actions_and_returns_vec_env_shapes():
    env = BatchedReducedEnv(num_envs=4, seed=0)
    obs = env.reset()
    assert obs.shape == (4, 19) and obs.dtype == np.float32
    obs, rewards, dones, infos = env.step(np.array([0, 1, 2, 15]))
    assert rewards.shape == (4,) and dones.shape == (4,) and len(infos) == 4
    assert np.all(np.abs(obs) <= 10) and np.all(np.isfinite(rewards))
    before = env.task.time_s.copy()
    with pytest.raises(ValueError, match="discrete action must be in \\[0, 15\\]"):
        env.step(np.array([0, 1, 2, 16]))
    np.testing.assert_array_equal(env.task.time_s, before)  # a refused batch changes nothing
    with pytest.raises(ValueError, match="discrete actions must be 4 integers"):
        env.step(np.zeros(3, int))
    with pytest.raises(ValueError, match="discrete action must be an integer"):
        env.step(np.array([0.5, 1, 2, 3]))
    cont = BatchedReducedEnv(num_envs=2, action_type="continuous", seed=0)
    cont.reset()
    with pytest.raises(ValueError, match="continuous action must be finite"):
        cont.step(np.array([[0.0, np.nan], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="num_envs must be an integer"):
        BatchedReducedEnv(num_envs=0)


def test_rewards_are_the_sum_of_their_terms_in_every_env():
    envs = [ProtocolEnv(backend="reduced"), BatchedReducedEnv(num_envs=3, seed=2)]
    rng = np.random.default_rng(4)
    single = envs[0]
    single.reset(seed=1)
    for _ in range(80):
        _, r, te, tr, info = single.step(int(rng.integers(16)))
        assert r == pytest.approx(sum(info["reward_terms"].values()), abs=1e-12)
        if te or tr:
            single.reset()
    batched = envs[1]
    batched.reset()
    for _ in range(80):
        _, rewards, _, infos = batched.step(rng.integers(16, size=3))
        for r, info in zip(rewards, infos, strict=True):
            assert r == pytest.approx(sum(info["reward_terms"].values()), abs=1e-5)


def test_batched_env_is_deterministic_per_seed():
    runs = []
    for _ in range(2):
        env = BatchedReducedEnv(num_envs=8, seed=5)
        env.reset()
        rng = np.random.default_rng(0)
        rewards = [env.step(rng.integers(16, size=8))[1] for _ in range(60)]
        runs.append(np.array(rewards))
    np.testing.assert_array_equal(runs[0], runs[1])
