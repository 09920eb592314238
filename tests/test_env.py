"""BeetleSim/SinePath-v0: Gymnasium conventions, determinism, task rules, rewards, rendering."""

import hashlib
import os
import pathlib
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3 import A2C, DQN, PPO, SAC
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import beetle_sim  # noqa: F401  (registers the env)
from beetle_sim.envs import OBSERVATION, SinePathEnv
from beetle_sim.envs.sine_path import OBS_INDEX

ENV_ID = "BeetleSim/SinePath-v0"


@pytest.fixture(scope="module")
def env():
    return SinePathEnv()


@pytest.mark.parametrize("action_type", ["discrete", "continuous"])
def test_env_checkers_pass(action_type):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # checkers warn about unbounded-time envs; failures raise
        check_env(gym.make(ENV_ID, action_type=action_type).unwrapped, skip_render_check=True)
        sb3_check_env(gym.make(ENV_ID, action_type=action_type).unwrapped, warn=False)


@pytest.mark.parametrize("action_type", ["discrete", "continuous"])
def test_ppo_runs_2000_steps(action_type):
    # The SB3 contract is the point here, not the body: the reduced backend runs the same task code.
    env = gym.make(ENV_ID, action_type=action_type, backend="reduced")
    model = PPO("MlpPolicy", env, n_steps=500, batch_size=100, seed=0)
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(2000)
    # It learned from the env's own rollouts: the weights moved, the beetle moved in the
    # observations it collected, and episodes ended (Monitor logged them).
    assert any(not (a == b.detach()).all() for a, b in zip(before, model.policy.parameters(), strict=True))
    xy = model.rollout_buffer.observations.reshape(-1, len(OBSERVATION))[:, :2]
    assert np.ptp(xy, axis=0).min() > 0.01 and np.all(np.abs(xy) <= 10)
    assert len(model.ep_info_buffer) >= 1
    assert pathlib.Path(model.logger.get_dir()).is_relative_to(os.environ["SB3_LOGDIR"])  # not a new folder in /tmp


@pytest.mark.parametrize(
    ("algo", "action_type"), [(A2C, "discrete"), (A2C, "continuous"), (DQN, "discrete"), (SAC, "continuous")]
)
def test_other_algorithms_train_unmodified(algo, action_type):
    kwargs = {"learning_starts": 16, "batch_size": 16} if algo in (DQN, SAC) else {"n_steps": 16}
    model = algo("MlpPolicy", gym.make(ENV_ID, action_type=action_type), seed=0, **kwargs)
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(48)
    assert any(not (a == b.detach()).all() for a, b in zip(before, model.policy.parameters(), strict=True))


def test_make_vec_works():
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", t_update=1.5)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2, len(OBSERVATION))
    obs, reward, *_ = venv.step(venv.action_space.sample())
    assert obs.shape == (2, len(OBSERVATION)) and reward.shape == (2,)
    venv.close()


def _rollout_digest(seed: int, steps: int = 6) -> str:
    env = SinePathEnv(t_update=1.0)
    obs, _ = env.reset(seed=seed, options={"beetle_id": 3})
    chunks = [obs]
    for k in range(steps):
        obs, reward, terminated, truncated, _ = env.step([0, 1, 5, 12][k % 4])
        chunks += [obs, np.array([reward])]
        if terminated or truncated:
            break
    return hashlib.sha256(np.concatenate(chunks).tobytes()).hexdigest()


def test_same_seed_same_episode_across_processes():
    code = "from tests.test_env import _rollout_digest; print(_rollout_digest(11))"
    repo = pathlib.Path(__file__).resolve().parents[1]
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=repo)
    assert other.stdout.strip() == _rollout_digest(11)
    assert _rollout_digest(11) != _rollout_digest(12)


def test_an_episode_without_stimuli_fails_at_the_edge_or_timeout(env):
    obs, info = env.reset(seed=4)
    done, rewards = False, []
    while not done:
        obs, reward, terminated, truncated, info = env.step(0)
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        rewards.append(reward)
        done = terminated or truncated
    assert info["outcome"] in ("left_floor", "timeout") and info["success"] is False
    assert terminated == (info["outcome"] == "left_floor") and truncated == (info["outcome"] == "timeout")
    assert info["stimuli"] == [] and info["trajectory"].shape[1] == 4
    assert 0.0 <= info["lost_frame_fraction"] <= 1.0
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)


def test_reward_is_the_sum_of_its_named_terms(env):
    env.reset(seed=1)
    for action in (1, 0, 9, 2, 1):
        _, reward, terminated, truncated, info = env.step(action)
        assert set(info["reward_terms"]) == {
            "progress",
            "path_distance",
            "success",
            "left_floor",
            "stimulation",
            "unilateral",
        }
        assert reward == pytest.approx(sum(info["reward_terms"].values()), abs=1e-12)
        if terminated or truncated:
            break


def test_a_unilateral_run_is_observed_and_penalised_once_at_the_exclusion_limit():
    # Decisions 1 s apart (0.6 s + the 0.4 s train): 21 of them leave the beetle on the floor.
    env = SinePathEnv(backend="reduced", t_update=0.6, max_time_s=120.0, reward_weights={"left_floor": 0.0})
    obs, _ = env.reset(seed=3)
    run = OBSERVATION[OBS_INDEX["unilateral_run"]][2]
    penalties, counts = [], []
    for action in [2, 0, 9, *([2] * 16), 1, 3]:  # left, none, right, 16 x left, elytra, left
        obs, _, terminated, truncated, info = env.step(action)
        penalties.append(info["reward_terms"]["unilateral"])
        counts.append(round(float(obs[OBS_INDEX["unilateral_run"]]) * run))
        if terminated or truncated:
            break
    assert counts[:4] == [1, 1, 1, 1] and counts[2 + 15] == 15 and counts[-2:] == [0, 1]
    assert penalties.count(-10.0) == 1 and penalties[2 + 15] == -10.0


def test_info_carries_true_state_and_stimuli_the_observation_does_not(env):
    obs, info = env.reset(seed=2, options={"beetle_id": 7})
    assert info["beetle_id"] == 7 and len(info["true_pose"]) == 3
    _, _, _, _, info = env.step(9)  # right antenna, 10 Hz
    assert info["stimulus"]["kind"] == "antenna" and info["stimulus"]["side"] == "right"
    assert info["stimulus"]["frequency_hz"] == 10.0
    assert len(obs) == len(OBSERVATION)


def test_waypoint_paths_work_and_paths_off_the_floor_are_refused():
    env = SinePathEnv(waypoints_mm=[[-300.0, 0.0], [0.0, 50.0], [300.0, 0.0]])
    assert env.unwrapped.path.length_mm == pytest.approx(2 * np.hypot(300.0, 50.0))
    _obs, _ = env.reset(seed=0)
    env.step(1)
    with pytest.raises(ValueError, match="path leaves the floor"):
        SinePathEnv(waypoints_mm=[[0.0, 0.0], [700.0, 0.0]])
    with pytest.raises(ValueError, match="path leaves the floor"):
        SinePathEnv(path_amplitude_mm=400.0)
    with pytest.raises(ValueError, match="N x 2"):
        SinePathEnv(waypoints_mm=[1.0, 2.0, 3.0])


def test_default_path_is_the_papers_sine():
    path = SinePathEnv().path
    assert path.length_mm == pytest.approx(1122.0, abs=2.0)
    assert np.allclose(path.origin_mm, [-425.0, 0.0]) and np.allclose(path.destination_mm, [425.0, 0.0])
    reverse = SinePathEnv(reverse=True).path
    assert np.allclose(reverse.origin_mm, path.destination_mm)
    arc, lateral, _ = path.project(np.array([[0.0, 0.0], [0.0, 30.0]]))
    assert arc[0] == pytest.approx(path.length_mm / 2, abs=1.0) and lateral[1] == pytest.approx(
        30.0 * np.cos(np.arctan(170 * 2 * np.pi / 850)), abs=1.0
    )


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"t_update": 0.2}, r"t_update must be in \[0.5, 60\], got 0.2"),
        ({"t_update": float("nan")}, "t_update must be"),
        ({"action_type": "joystick"}, "action_type must be 'discrete' or 'continuous', got 'joystick'"),
        ({"render_mode": "human"}, "render_mode must be None or 'rgb_array'"),
        ({"lookahead_mm": -5.0}, r"lookahead_mm must be in \[1.0, 1000.0\]"),
        ({"decision_clock": "onset"}, "decision_clock must be one of after_train, fixed, got 'onset'"),
        (
            {"reward_weights": {"progress": float("inf")}},
            r"RewardWeights.progress must be in \[-1000000.0, 1000000.0\], got inf",
        ),
    ],
)
def test_bad_kwargs_raise_clear_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SinePathEnv(**kwargs)


@pytest.mark.parametrize(
    ("action_type", "action", "message"),
    [
        ("discrete", 16, r"discrete action must be in \[0, 15\], got 16"),
        ("discrete", 1.5, "discrete action must be an integer"),
        ("continuous", np.array([np.nan, 0.0]), "continuous action must be finite"),
        ("continuous", np.zeros(3), r"continuous action must have shape \(2,\)"),
        ("continuous", np.array([1.5, 0.0]), r"continuous action must be in \[-1, 1\]\^2"),
    ],
)
def test_bad_actions_raise_clear_errors(action_type, action, message):
    env = SinePathEnv(action_type=action_type)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


@pytest.mark.parametrize(("clock", "extra_s"), [("after_train", (0.0, 0.2, 0.4)), ("fixed", (0.0, 0.0, 0.0))])
def test_the_next_decision_waits_out_the_train_on_the_after_train_clock(clock, extra_s):
    env = SinePathEnv(t_update=1.5, backend="reduced", decision_clock=clock)
    env.reset(seed=3)
    for action, extra in zip((0, 1, 15), extra_s, strict=True):  # none, elytra, right antenna at 40 Hz
        before = env.task.time_s[0]
        env.step(action)
        assert env.task.time_s[0] - before == pytest.approx(1.5 + extra, abs=0.011)


def test_continuous_actions_map_to_side_and_frequency():
    env = SinePathEnv(action_type="continuous")
    left_turn = env.decode_action(np.array([1.0, 0.0]))
    assert left_turn.side == "right" and left_turn.frequency_hz == 40.0
    assert env.decode_action(np.array([-0.1, 0.0])).frequency_hz == 10.0
    assert env.decode_action(np.array([0.05, 0.5])).kind == "elytra"
    assert env.decode_action(np.array([0.05, -0.5])) is None


def test_sessions_carry_over_and_reset_on_request(env):
    env.reset(seed=0, options={"beetle_id": 2, "new_session": True})
    for _ in range(20):
        _, _, terminated, truncated, info = env.step(2 + (_ % 2) * 7)
        if terminated or truncated:
            break
    tired = info["session"]["responsiveness"]
    _, info = env.reset(seed=1, options={"beetle_id": 2, "new_session": False, "rest_s": 300})
    carried = info["session"]["responsiveness"]
    assert tired["left"] < carried["left"] < 1.0  # rested, but the session went on
    _, info = env.reset(seed=1, options={"beetle_id": 2})
    assert info["session"]["responsiveness"]["left"] == 1.0
    with pytest.raises(ValueError, match="reset options must be among"):
        env.reset(seed=0, options={"beetle": 2})


def test_rgb_array_frames_have_the_right_shape_and_content():
    env = SinePathEnv(render_mode="rgb_array", render_size=(240, 320))
    env.reset(seed=0)
    env.step(1)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 20  # not blank: floor, path, circles
    assert (frame.reshape(-1, 3) > 200).all(axis=1).mean() > 0.2  # the white sheet fills the view
    env.close()
    assert SinePathEnv().render() is None


def test_render_command_writes_a_video(tmp_path):
    from beetle_sim.experiments.cli import main

    out = tmp_path / "trial.mp4"
    main(["render", "--out", str(out), "--max-time", "2", "--fps", "5"])
    assert out.stat().st_size > 1000


def test_the_docs_document_every_observation_component():
    readme = (pathlib.Path(__file__).resolve().parents[1] / "docs" / "env.md").read_text()
    for k, (name, unit, _) in enumerate(OBSERVATION):
        assert f"| {k} | `{name}` | {unit} |" in readme, name


@pytest.mark.parametrize(
    "waypoints",
    [[[0.0, 0.0], [30.0, 0.0]], [[0.0, 0.0], [200.0, 0.0], [200.0, 150.0], [0.0, 10.0]]],
    ids=["shorter than the goal radius", "closed"],
)
def test_a_path_that_would_succeed_at_once_is_refused(waypoints):
    with pytest.raises(ValueError, match="within goal_radius_mm 40: a trial would end at once"):
        SinePathEnv(backend="reduced", waypoints_mm=waypoints)


def test_the_registered_env_runs_the_papers_controller_as_it_comes():
    """``gym.make`` with no arguments and the shipped P-controller work together."""
    from beetle_sim.controllers import PController

    env = gym.make(ENV_ID, backend="reduced")
    controller = PController(env.unwrapped.path, kp=0.5)
    obs, _ = env.reset(seed=0)
    controller.reset()
    for _ in range(40):
        obs, _, terminated, truncated, info = env.step(controller.act(obs))
        if terminated or truncated:
            break
    assert info["stimulus"]["kind"] in ("antenna", "elytra", "none") and env.unwrapped.action_type == "continuous"


def test_render_can_drive_the_trial_with_the_papers_controller():
    from beetle_sim.experiments.render_cmd import make_policy

    env = SinePathEnv(backend="reduced", action_type="continuous")
    policy = make_policy("pcontroller", env, seed=0)
    obs, _ = env.reset(seed=0)
    action = policy(obs)
    assert np.shape(action) == (2,)
    env.step(action)
