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


def test_the_reduced_body_realises_a_growing_yaw_rate_later_and_a_falling_one_as_fast():
    """A yaw step up and back down, beside a speed step: with the onset lag the yaw rate rises
    behind the amplitude lag the speed follows and falls with it; without it (0) both follow the
    amplitude lag alone; the steady rate is the map's either way; a bad time constant is refused."""
    from beetle_sim.drive_map import load_drive_map
    from beetle_sim.reduced import YAW_ONSET_TAU_S, ReducedBody

    drive_map = load_drive_map()
    n = 100  # 1 s at the 10 ms step

    def realised(tau: float, yaw: np.ndarray) -> np.ndarray:
        body = ReducedBody(drive_map, yaw_onset_tau_s=tau)
        speed = np.full((1, n), 20.0)
        body.start_move([0], speed, np.zeros((1, n)), np.array([n]))()  # walking straight
        heading = []
        for k in range(n):  # one step at a time: the realised rate is the heading's increment
            before = body.pose[0, 2]
            body.start_move([0], speed[:, :1], yaw[None, k : k + 1], np.array([1]))()
            heading.append(np.degrees(body.pose[0, 2] - before) / body.dt)
        return np.array(heading)

    up = np.full(n, 80.0)
    up[60:] = 0.0
    fast, onset = realised(0.0, up), realised(YAW_ONSET_TAU_S, up)
    steady = ReducedBody(drive_map).lookup(np.array(20.0), np.array(80.0))[1]
    assert np.all(onset[:50] < fast[:50] - 1e-9) and np.all(onset <= fast + 1e-9)
    assert abs(fast[50] - steady) < 1e-3 * abs(steady)  # the steady state is the map's
    assert abs(onset[55] - steady) < 0.02 * abs(steady)
    np.testing.assert_allclose(onset[70:], fast[70:], rtol=1e-6, atol=1e-9)  # the fall is not held back
    with pytest.raises(ValueError, match=r"yaw_onset_tau_s must be in \[0.0, 1.0\], got -0.1"):
        ReducedBody(drive_map, yaw_onset_tau_s=-0.1)


def test_validation_compares_the_exclusions_and_the_navigation_turns_the_calibration_fits():
    """The sweep checks ``validate-reduced`` adds for the behaviour calibration: the unilateral
    exclusions within two binomial SEs of a difference, and the pooled turning angle of the
    analysed Kp 0.5 navigations in the stimulated direction (left antenna: clockwise, negative)."""
    from beetle_sim.experiments.comparison import MEASURES
    from beetle_sim.experiments.responses import navigation_turn
    from beetle_sim.experiments.validate import sweep_checks, unilateral_tolerance

    def record(kp, excluded, exclusion, sides, angles):
        measures = {name: 10.0 for name, _ in MEASURES}
        fields = {"t_update": 1.0, "excluded": excluded, "exclusion": exclusion, "success": True}
        turns = {"turn_sides": sides, "frequencies_hz": [20] * len(sides), "turning_angles_deg": angles}
        return {"kp": kp, **fields, **measures, **turns}

    assert unilateral_tolerance(61, 228) == pytest.approx(2 * np.sqrt(2 * 228 * (61 / 228) * (167 / 228)))
    assert unilateral_tolerance(0, 228) == 1.0
    kept = record(0.5, False, "", ["left", "right", "left"], [-20.0, 10.0, 5.0])
    other_kp = record(0.25, False, "", ["right"], [90.0])
    excluded = record(0.5, True, "unilateral", ["right"], [90.0])
    assert navigation_turn([kept, other_kp, excluded]) == pytest.approx((20.0 + 10.0 - 5.0) / 3)
    physics = [kept] * 6 + [excluded] * 4
    checks = {c["check"]: c for c in sweep_checks(physics, [kept] * 10)}
    unilateral = checks["unilateral exclusions (trials)"]
    assert (unilateral["physics"], unilateral["reduced"]) == (4, 0)
    assert unilateral["holds"] is (4 <= unilateral_tolerance(4, 10))
    assert checks["turning angle deg, analysed Kp 0.5 navigations"]["holds"]


def test_validation_runs_the_beetles_its_set_names_and_says_so():
    """``validate-reduced --set``: the overrides reach the beetles it characterises (a doubled
    yaw-rate scale turns further in every cell) and its report names them."""
    from beetle_sim.experiments.validate import characterize, validation_md

    def turns(overrides):
        table = characterize("reduced", 8, 0, Executor(), "prior", overrides)["table_s1"]
        return np.array([abs(row["mean_deg"]) for row in table])

    assert np.all(turns({"yaw_rate_scale": 2.0}) > 1.3 * turns({}))
    text = validation_md([], {}, "prior", {"yaw_rate_scale": 2.0})
    assert "profile `prior` with yaw_rate_scale=2" in text
    assert "`beetle-sim validate-reduced --profile prior --set yaw_rate_scale=2`" in text


def test_the_motion_table_is_built_once_per_drive_map_and_follows_its_content():
    """Bodies on one drive map share its table (built once per process); a map whose weights
    differ gets a table of its own, the one a first build of that map gives."""
    from dataclasses import replace

    from beetle_sim.drive_map import load_drive_map
    from beetle_sim.reduced import ReducedBody, _lookup_of

    drive_map = load_drive_map()
    first, second = ReducedBody(drive_map), ReducedBody(load_drive_map(), num_bodies=3)
    assert second.table is first.table and not first.table.flags.writeable
    weights = (drive_map.weights[0] * 1.1, *drive_map.weights[1:])
    edited = ReducedBody(replace(drive_map, weights=weights))
    assert not np.array_equal(edited.table, first.table)
    _lookup_of.cache_clear()  # the edited map's table built afresh equals the cached one
    np.testing.assert_array_equal(ReducedBody(replace(drive_map, weights=weights)).table, edited.table)
    with pytest.raises(ValueError, match="no calibration grid"):
        ReducedBody(replace(drive_map, meta={}))


def test_a_backward_walk_goes_through_the_mirrored_drive_on_both_bodies():
    """A negative desired speed: the drive map's mirrored drive (the forward drive of that speed,
    negated) and, on the reduced body, the table's motion at that speed, backwards."""
    from beetle_sim.drive_map import load_drive_map
    from beetle_sim.reduced import ReducedBody

    drive_map = load_drive_map()
    speed, yaw = np.array([20.0, 35.0, 5.0]), np.array([30.0, -10.0, 5.0])
    ahead, back = drive_map(speed, yaw), drive_map(-speed, yaw)
    np.testing.assert_array_equal(back[0], -ahead[0])
    np.testing.assert_array_equal(back[1], ahead[1])
    assert np.all(back[0] < 0)
    body = ReducedBody(drive_map)
    ahead, back = body.lookup(speed, yaw), body.lookup(-speed, yaw)
    np.testing.assert_array_equal(back[0], -ahead[0])
    np.testing.assert_array_equal(back[1], ahead[1])
    mixed = body.lookup(np.array([20.0, -20.0]), np.array([30.0, 30.0]))
    np.testing.assert_array_equal(mixed[:, 1], back[:, 0])
