"""Closing the loop: Table S1 simulated from physics trajectories, and the fit/calibrate commands."""

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from beetle_sim.beetle import Beetles, make_beetle
from beetle_sim.characterization import CharacterizationProtocol, frequency_bin, run_characterization
from beetle_sim.drive_map import load_drive_map
from beetle_sim.envs.mocap import MocapParams
from beetle_sim.experiments.cli import main
from beetle_sim.fit import _emulate, _Emulation, cell_stats, emulated_angles, profile_likelihood, stored_realisation
from beetle_sim.model_files import FIT_FILES, assets_dir
from beetle_sim.reference import load_table_s1
from beetle_sim.response import load_response_params
from beetle_sim.stimuli import AntennaStimulus

EXE = [sys.executable, "-m", "beetle_sim.experiments.cli"]


def _last_json(text: str) -> dict:
    return json.loads(text.strip().splitlines()[-1])


def test_small_characterisation_writes_the_table_and_figures(tmp_path, capsys):
    out = tmp_path / "char"
    main(
        [
            "characterize",
            "--beetles",
            "2",
            "--stimuli",
            "24",
            "--elytra-stimuli",
            "4",
            "--workers",
            "1",
            "--out",
            str(out),
            "--json",
        ]
    )
    result = _last_json(capsys.readouterr().out)
    rows = result["table_s1"]
    assert [(r["side"], r["freq_low_hz"], r["freq_high_hz"]) for r in rows] == [
        (r["side"], r["freq_low_hz"], r["freq_high_hz"]) for r in load_table_s1()
    ]
    assert sum(r["n"] for r in rows) <= 48
    assert all(set(r) == {"side", "freq_low_hz", "freq_high_hz", "mean_deg", "sd_deg", "n"} for r in rows)
    left = [r["mean_deg"] for r in rows if r["side"] == "left" and r["n"] > 1]
    right = [r["mean_deg"] for r in rows if r["side"] == "right" and r["n"] > 1]
    assert max(left) < 0 < min(right)  # contralateral turns
    assert result["elytra_speed_gain_mm_s"] > 10
    for name in (
        "stimuli.csv",
        "table_s1.csv",
        "summary.json",
        "fig1d_angular_speed.png",
        "fig1e_turning_angle.png",
        "fig1f_forward_speed.png",
    ):
        assert (out / name).stat().st_size > 0


def test_characterisation_is_the_same_with_parallel_workers(tmp_path, capsys):
    results = []
    for workers in ("1", "2"):
        main(
            [
                "characterize",
                "--beetles",
                "2",
                "--stimuli",
                "6",
                "--elytra-stimuli",
                "1",
                "--workers",
                workers,
                "--out",
                str(tmp_path / workers),
                "--json",
            ]
        )
        results.append(_last_json(capsys.readouterr().out)["table_s1"])
    assert results[0] == results[1]


@pytest.mark.slow
def test_full_characterisation_reproduces_table_s1(tmp_path):
    """Issue 3's acceptance: defaults on the fit's beetle (``s1``, the default then), physics
    trajectories, Table S1 within tolerance."""
    done = subprocess.run(
        [*EXE, "characterize", "--profile", "s1", "--out", str(tmp_path), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    result = _last_json(done.stdout)
    for sim, paper in zip(result["table_s1"], load_table_s1(), strict=True):
        assert abs(sim["mean_deg"] - paper["mean_deg"]) <= 2.5, (sim, paper)
        assert abs(sim["sd_deg"] - paper["sd_deg"]) <= 0.35 * paper["sd_deg"], (sim, paper)
    for side in ("left", "right"):
        means = [abs(r["mean_deg"]) for r in result["table_s1"] if r["side"] == side]
        assert means == sorted(means)
    assert 30.0 <= result["elytra_speed_gain_mm_s"] <= 50.0
    assert result["wall_s"] < 600


def test_the_captured_measures_are_the_true_ones_through_an_ideal_capture_and_lag_through_the_papers():
    """The characterisation's second measurement, through the motion capture (the navigations'
    functions on the filtered trajectory): with no noise, no loss and no averaging it gives the
    true-pose angles and gains (up to the 100 Hz frames); through the default capture the 0.1 s
    trailing average and the lost frames shrink both, the elytra gain most (docs/measured.md)."""
    beetle = make_beetle("reduced", 0, load_response_params(profile="s1"))
    ideal = MocapParams(position_noise_mm=0.0, heading_noise_deg=0.0, loss_alpha=1e-3, filter_window_s=0.0)
    runs = [
        run_characterization(CharacterizationProtocol(beetles=6, capture=c), beetle) for c in (ideal, MocapParams())
    ]
    for run in runs:
        assert len(run.captured_angle_deg) == len(run.angle_deg) and len(run.captured_elytra_gain_mm_s) == 60
    true, seen = np.array(runs[0].angle_deg), np.array(runs[0].captured_angle_deg)
    assert np.allclose(seen, true, atol=0.5)
    assert runs[1].angle_deg == runs[0].angle_deg  # the capture draws from a stream of its own
    gains = [np.mean(r.elytra_gain_mm_s) for r in runs]
    assert gains[0] == gains[1] and abs(np.mean(runs[0].captured_elytra_gain_mm_s) - gains[0]) < 1.5
    assert np.mean(np.abs(runs[1].captured_angle_deg)) < 0.97 * np.mean(np.abs(true))
    assert np.mean(runs[1].captured_elytra_gain_mm_s) < gains[0] - 3.0


@pytest.mark.parametrize("fit_file", FIT_FILES)
def test_the_committed_parameters_reproduce_table_s1_on_beetles_the_fit_never_saw(fit_file):
    """Each committed fit (true poses: ``s1``'s; through the capture: ``prior``'s and
    ``calibrated``'s), through the fit's emulation and its own stored realisation curve,
    recomputed here on a Monte-Carlo population of another seed: each Table S1 cell's mean within
    2 deg and SD within 25 %. Fails if the parameters, the emulation or the curve change."""
    params = load_response_params(assets_dir() / fit_file, profile="s1")  # the fit alone
    realisation, _ = stored_realisation(assets_dir() / fit_file)
    protocol = CharacterizationProtocol()
    fit_seed = json.loads((assets_dir() / fit_file).read_text())["report"]["seed"]
    emu = _emulate(params, protocol, beetles=400, seed=fit_seed + 2027)
    stats = cell_stats(emu.side, emu.bin, emulated_angles(params, emu, protocol, realisation), protocol.outlier_sd)
    for paper, (mean, sd) in zip(load_table_s1(), stats, strict=True):
        assert abs(mean - paper["mean_deg"]) <= 2.0, (paper, mean)
        assert abs(sd - paper["sd_deg"]) <= 0.25 * paper["sd_deg"], (paper, sd)


@pytest.mark.parametrize(
    ("side", "frequency_hz", "yaw_rate_scale"), [("left", 12.0, 1.0), ("right", 30.0, 1.0), ("right", 40.0, 1.42)]
)
def test_the_fits_emulated_turn_is_the_response_models_turn(side, frequency_hz, yaw_rate_scale):
    """The fit's closed-form turning angle is what the simulator's response model produces over
    the turn window for the same stimulus (no gain scatter, no wander, a fresh session), at the
    fit's yaw rates and scaled as a calibration scales them (1.42, the ninth bank's)."""
    params = replace(
        load_response_params(profile="s1"),
        gain_log_sd=(0.0, 0.0),
        wander_yaw_sd_deg_s=0.0,
        yaw_rate_scale=yaw_rate_scale,
    )
    protocol = CharacterizationProtocol()
    beetles = Beetles(1, "reduced", params=params)
    beetles.select(0, 3)
    beetles.start_trial(0, seed=1)
    stimulus = AntennaStimulus(side, frequency_hz)
    beetles.stimulate([0], [stimulus])
    yaw, _ = beetles.cns.advance([0], [round(protocol.turn_window_s / beetles.dt)])
    simulated = float(yaw.sum() * beetles.dt)
    k = 0 if side == "left" else 1
    one = _Emulation(
        side=np.array([k]),
        frequency=np.array([frequency_hz]),
        duration=np.array([stimulus.duration_s]),
        bin=np.array([frequency_bin(frequency_hz)]),
        attenuation=np.ones(1),
        lost=np.zeros(1),
        z_beetle=np.zeros(1),
        z_stimulus=np.zeros(1),
        wander_deg=np.zeros(1),
        elytra_attenuation=np.ones(1),
        elytra_duration_s=0.2,
        z_realisation=np.zeros(1),
        u_failure=np.full(1, 0.5),
    )
    emulated = float(emulated_angles(params, one, protocol)[0])
    assert abs(simulated) > 5.0
    assert simulated == pytest.approx(emulated, rel=0.01)  # a 10 ms Riemann sum of the closed form
    # A response that fails: missed (the wander alone, none here) or a stop; 0.5 < 0.6 misses,
    # 0.5 < 0.2 + 0.4 stops, as ResponseModel._answered slices one uniform.
    for failing in (
        {"antenna_miss_probability": 0.6},
        {"antenna_miss_probability": 0.2, "antenna_stop_probability": 0.4},
    ):
        assert emulated_angles(replace(params, **failing), one, protocol)[0] == 0.0
    assert emulated_angles(replace(params, antenna_miss_probability=0.4), one, protocol)[0] == emulated


def test_the_profile_tells_which_failure_rates_table_s1_allows():
    """Table S1's cells weigh the responses that fail (the fit's emulation holds them): with the
    turning parameters refitted at each rate, a 10 % miss rate fits as well as none, 30 % does not."""
    rows = profile_likelihood("antenna_miss_probability", [0.0, 0.1, 0.3], beetles=200)
    ratio = {r["value"]: r["likelihood_ratio"] for r in rows}
    assert ratio[0.3] > 10.0 and ratio[0.1] < 4.0 and ratio[0.0] < 6.0


def test_calibrate_regenerates_a_usable_drive_map(tmp_path, capsys):
    out = tmp_path / "drive_map.json"
    main(["calibrate", "--grid-step", "0.5", "--held-out", "2", "--out", str(out), "--json"])
    report = _last_json(capsys.readouterr().out)["report"]
    assert report["training_rollouts"] == 9
    assert np.isfinite(report["held_out_yaw_rmse_deg_s"])
    drive = load_drive_map(out)
    forward, turn = drive(np.array([0.0, 20.0]), np.array([0.0, 0.0]))
    assert abs(forward[0]) < 1e-12 and abs(turn[0]) < 1e-12  # no drive at rest, to rounding
    assert forward[1] > 0.0


def test_fit_regenerates_its_file_and_reports_each_cell(tmp_path, capsys):
    out = tmp_path / "response_fit.json"
    main(["fit", "--beetles", "40", "--physics-beetles", "1", "--workers", "1", "--out", str(out), "--json"])
    result = _last_json(capsys.readouterr().out)
    assert len(result["report"]["cells"]) == 8
    assert {"paper_mean_deg", "fit_mean_deg", "paper_sd_deg", "fit_sd_deg"} <= set(result["report"]["cells"][0])
    assert load_response_params(out).yaw_rate_deg_s == tuple(tuple(r) for r in result["fitted"]["yaw_rate_deg_s"])


def test_the_fits_physics_stage_reads_the_measure_it_is_given(monkeypatch):
    """``fit --measure captured`` realises the command through the capture's readings of the same
    run, ``true`` through the body's; any other measure is refused by name."""
    import beetle_sim.characterization as characterization
    from beetle_sim.characterization import CharacterizationResult
    from beetle_sim.fit import measure_realisation, realise

    commanded = np.linspace(-40.0, 40.0, 41)
    run = CharacterizationResult(
        angle_deg=list(1.1 * commanded),
        captured_angle_deg=list(0.9 * commanded),
        commanded_angle_deg=list(commanded),
        elytra_gain_mm_s=[40.0, 44.0],
        captured_elytra_gain_mm_s=[30.0, 33.0],
        commanded_elytra_gain_mm_s=[50.0, 55.0],
    )
    monkeypatch.setattr(characterization, "run_characterization", lambda *args, **kwargs: run)
    params, protocol = load_response_params(profile="s1"), CharacterizationProtocol()
    for measure, slope, elytra in (("true", 1.1, 0.8), ("captured", 0.9, 0.6)):
        curve, ratio, stage = measure_realisation(params, None, protocol, 1, 0, measure=measure)
        assert np.allclose(realise(commanded, curve), slope * commanded) and ratio == pytest.approx(elytra)
        assert stage["measure"] == measure
    with pytest.raises(ValueError, match=r"measure must be one of .*'filtered'"):
        measure_realisation(params, None, protocol, 1, 0, measure="filtered")
    with pytest.raises(TypeError, match=r"CharacterizationProtocol\.capture must be a MocapParams, got 0\.1"):
        CharacterizationProtocol(capture=0.1)


def test_profile_tells_which_wander_table_s1_allows(tmp_path, capsys):
    out = tmp_path / "profile"
    main(["profile", "--param", "wander_yaw_sd_deg_s=0,24", "--beetles", "100", "--out", str(out), "--json"])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    rows = {r["value"]: r for r in result["rows"]}
    assert sorted(rows) == [0.0, 8.0, 24.0]  # the default is always profiled
    assert min(r["likelihood_ratio"] for r in rows.values()) == 0.0
    # The wander adds to every turning angle, so a large one widens the cells' SDs past the paper's.
    assert rows[24.0]["p_value"] < 1e-3 < rows[0.0]["p_value"]
    assert "| 8 (default) |" in (out / "profile.md").read_text()


def test_profile_refuses_fitted_or_unknown_parameters():
    from beetle_sim.fit import profile_likelihood

    for name in ("gain_log_sd", "no_such_field"):
        with pytest.raises(ValueError, match="assumed ResponseParams field"):
            profile_likelihood(name, [1.0])


def test_profile_holds_other_assumptions_with(tmp_path, capsys):
    out = tmp_path / "profile"
    base = ["profile", "--param", "wander_yaw_sd_deg_s=8", "--beetles", "100", "--out", str(out), "--json"]
    main(base)
    default = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["rows"][0]
    main([*base, "--with", "wander_tau_s=2"])
    slow = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["rows"][0]
    # A slower wander turns the heading further within the 0.6 s window: a worse fit at the same SD.
    assert slow["negative_log_likelihood"] > default["negative_log_likelihood"]
    assert "`wander_tau_s` = 2" in (out / "profile.md").read_text()
    with pytest.raises(SystemExit):
        main([*base, "--with", "wander_yaw_sd_deg_s=4"])
    assert "--with takes one value of another parameter" in capsys.readouterr().err


def _alive(pid: int) -> bool:
    try:
        state = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False
    return state != "Z"


def _ray_workers(proc) -> dict[int, str]:
    """Wait until two Ray workers of ``proc`` run a unit of work (``ray::_unit``: the executor's
    task; Ray's agents, ``ray::DashboardAgent`` and ``ray::RuntimeEnvAgent``, start earlier, while
    ``ray.init`` runs, before the command is at work); return every process below it."""
    import time

    from tests.conftest import _descendants

    deadline, workers = time.time() + 60, []
    while time.time() < deadline and len(workers) < 2:
        time.sleep(0.2)
        below = dict(_descendants(proc.pid))
        workers = [pid for pid, cmd in below.items() if cmd.startswith("ray::_unit")]
    assert len(workers) >= 2, "the Ray workers did not start"
    return dict(_descendants(proc.pid))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_characterisation_workers_die_with_a_killed_parent(tmp_path):
    """SIGKILL the command mid-run: its Ray workers, and the embedded Ray instance, end with it."""
    import time

    args = ["characterize", "--beetles", "8", "--stimuli", "60", "--workers", "2", "--out", str(tmp_path)]
    proc = subprocess.Popen([*EXE, *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    everything = _ray_workers(proc)
    time.sleep(2.0)  # both are inside a beetle now
    proc.kill()
    proc.wait()
    deadline = time.time() + 10.0
    while time.time() < deadline and any(_alive(pid) for pid in everything):
        time.sleep(0.1)
    assert not [cmd for pid, cmd in everything.items() if _alive(pid)]  # Ray's own processes too


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_stops_a_characterisation_at_once(tmp_path):
    """SIGINT mid-run: the command exits within seconds with the resume hint, workers gone."""
    import signal
    import time

    args = ["characterize", "--beetles", "8", "--stimuli", "300", "--workers", "2", "--out", str(tmp_path)]
    from tests.conftest import interruptible

    proc = subprocess.Popen(
        [*EXE, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, preexec_fn=interruptible
    )
    everything = _ray_workers(proc)
    time.sleep(2.0)
    started = time.time()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert time.time() - started < 4.0, "waited for queued beetles"
    assert proc.returncode == 130 and "interrupted" in err
    deadline = time.time() + 10.0
    while time.time() < deadline and any(_alive(pid) for pid in everything):
        time.sleep(0.1)
    assert not [cmd for pid, cmd in everything.items() if _alive(pid)]
