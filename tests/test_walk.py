"""The gait-driven body: stands, walks straight, turns by sign, deterministic, converged, stable."""

import hashlib
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from mujoco import rollout

from beetle_sim.body import SimOptions
from beetle_sim.gait import CPG, Drive, GaitParams
from beetle_sim.walker import Walker, summarize

STRAIGHT = Drive(forward=0.6, turn=0.0)


def _digest(pose) -> str:
    stacked = np.stack([pose.time_s, pose.x_mm, pose.y_mm, pose.z_mm, pose.heading_rad])
    return hashlib.sha256(stacked.tobytes()).hexdigest()


def test_stands_still_with_zero_drive(walker):
    walker.reset()
    pose = walker.walk(2.0, 0.0, 0.0)
    assert 3.0 < pose.z_mm.min() and pose.z_mm.max() < 4.5
    assert np.hypot(pose.x_mm[-1], pose.y_mm[-1]) < 0.5
    assert abs(np.degrees(pose.heading_rad[-1])) < 0.5


def test_walks_straight_at_a_beetles_speed(walker):
    walker.reset(seed=0)
    stats = summarize(walker.walk(10.0, STRAIGHT.forward, STRAIGHT.turn))
    assert 10.0 <= stats["mean_speed_mm_s"] <= 40.0
    assert abs(stats["heading_drift_deg_per_s"]) < 1.0
    assert stats["net_displacement_mm"] > 0.9 * stats["mean_speed_mm_s"] * 10.0 * 0.9
    assert stats["min_height_mm"] > 3.0


@pytest.mark.parametrize(("turn", "sign"), [(0.5, 1.0), (-0.5, -1.0)])
def test_turns_left_for_positive_drive_and_right_for_negative(walker, turn, sign):
    walker.reset(seed=0)
    stats = summarize(walker.walk(5.0, 0.4, turn))
    assert sign * stats["heading_drift_deg_per_s"] > 30.0


def test_drive_spans_the_required_speed_and_turn_range(walker):
    speeds = []
    for forward in (0.25, 1.0):
        walker.reset(seed=0)
        speeds.append(summarize(walker.walk(5.0, forward, 0.0))["mean_speed_mm_s"])
    assert speeds[0] <= 5.0 and speeds[1] >= 70.0
    for turn in (1.0, -1.0):
        walker.reset(seed=0)
        rate = summarize(walker.walk(5.0, 0.0, turn))["heading_drift_deg_per_s"]
        assert np.sign(rate) == np.sign(turn) and abs(rate) >= 120.0


def test_same_seed_same_trajectory_and_seeds_differ(walker):
    digests = []
    for seed in (7, 7, 8):
        walker.reset(seed=seed)
        digests.append(_digest(walker.walk(2.0, 0.6, 0.2)))
    assert digests[0] == digests[1]
    assert digests[0] != digests[2]


def test_same_seed_same_trajectory_across_processes(walker):
    code = (
        "import hashlib, numpy as np\n"
        "from beetle_sim.walker import Walker\n"
        "w = Walker(); w.reset(seed=7); p = w.walk(2.0, 0.6, 0.2)\n"
        "s = np.stack([p.time_s, p.x_mm, p.y_mm, p.z_mm, p.heading_rad])\n"
        "print(hashlib.sha256(s.tobytes()).hexdigest())\n"
    )
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    walker.reset(seed=7)
    assert other.stdout.strip() == _digest(walker.walk(2.0, 0.6, 0.2))


@pytest.mark.parametrize("held_steps", [1, 10])
@pytest.mark.parametrize("seed", range(4))
def test_no_warnings_after_two_seconds_of_random_controls(walker, seed, held_steps):
    """Uniform random joint targets over the full ranges, new every step or every 20 ms."""
    model = walker.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    rng = np.random.default_rng(seed)
    low, high = model.actuator_ctrlrange.T
    n = int(2.0 / model.opt.timestep)
    control = np.repeat(rng.uniform(low, high, (n // held_steps, model.nu)), held_steps, axis=0)
    start = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(model, data, start, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    states, _ = rollout.rollout(model, data, start[None], control[None])
    assert np.all(np.isfinite(states))
    assert int(data.warning.number.sum()) == 0


def test_timestep_is_converged():
    """Over 30 s with a constant turn drive, dt and dt/2 agree within 10 % (speed, turn rate)."""
    chosen = SimOptions()
    results = []
    for dt in (chosen.timestep_s, chosen.timestep_s / 2):
        walker = Walker(options=SimOptions(timestep_s=dt))
        walker.reset(seed=1)
        results.append(summarize(walker.walk(30.0, 0.6, 0.3)))
    for key in ("mean_speed_mm_s", "heading_drift_deg_per_s"):
        coarse, fine = results[0][key], results[1][key]
        assert abs(coarse - fine) <= 0.10 * abs(fine), (key, coarse, fine)


def test_cpg_locks_into_a_tripod_from_perturbed_phases():
    cpg = CPG(Walker().anatomy, GaitParams())
    cpg.reset(np.random.default_rng(3))
    assert cpg.lock_error() > 0.1
    cpg.advance(np.full(500, 0.6), np.zeros(500), 0.002)
    assert cpg.lock_error() < 1e-6


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: Drive(forward=1.5), "Drive.forward"),
        (lambda: Drive(turn=float("nan")), "Drive.turn"),
        (lambda: GaitParams(duty_factor=0.95), "GaitParams.duty_factor"),
        (lambda: GaitParams(max_stride_hz=0.0), "GaitParams.max_stride_hz"),
    ],
)
def test_bad_drive_and_gait_values_raise(build, field):
    with pytest.raises(ValueError, match=field):
        build()


def test_a_timestep_past_the_stable_bound_is_refused_by_name(capsys):
    from beetle_sim.experiments.cli import main

    with pytest.raises(SystemExit):
        main(["walk", "--seconds", "1", "--timestep", "0.008"])
    err = capsys.readouterr().err
    assert "--timestep" in err and "0.005" in err and "0.008" in err


def _blowing_up(walker: Walker) -> Walker:
    """A walker stepped past its stable timestep (the options refuse it, so set on the model)."""
    walker.model.opt.timestep = 0.012
    return walker


def test_a_walk_that_blows_up_stops_and_says_so():
    walker = _blowing_up(Walker())
    walker.reset(seed=0)
    pose = walker.walk(10.0, 0.3, -0.8)
    assert walker.unstable
    assert len(pose.time_s) < round(10.0 / walker.dt)  # it stopped at the blow-up
    assert np.all(np.isfinite(pose.x_mm)) and np.all(np.diff(pose.time_s) > 0)  # nothing after it


def test_an_env_whose_body_blows_up_ends_as_unstable():
    from beetle_sim.envs.sine_path import SinePathEnv

    env = SinePathEnv(action_type="continuous")
    _blowing_up(env.beetle.walker)
    obs, _ = env.reset(seed=0)
    for _ in range(60):
        obs, _, terminated, truncated, info = env.step(np.array([0.8, 0.0], dtype=np.float32))
        assert np.all(np.isfinite(obs))
        if terminated or truncated:
            break
    assert terminated and info["outcome"] == "unstable" and info["unstable"]


@pytest.mark.parametrize(("forward", "turn"), [(0.5, 0.2), (0.8, -0.1), (0.6, 0.0)])
def test_the_body_walks_backwards_at_the_mirrored_drive_as_it_walks_forwards(walker, forward, turn):
    """The drive map's backward walk (a negative desired speed) takes the mirrored drive, which is
    right only as far as the body is symmetric front to back: at (-f, t) minus the speed of (f, t)
    and the same yaw rate."""
    from beetle_sim.drive_map import measure_motion

    ahead = measure_motion(walker, forward, turn, 1.0, 3.0, seed=0)
    back = measure_motion(walker, -forward, turn, 1.0, 3.0, seed=0)
    assert back[0] < 0 < ahead[0]
    assert -back[0] == pytest.approx(ahead[0], rel=0.05)
    assert back[1] == pytest.approx(ahead[1], rel=0.05, abs=1.0)
