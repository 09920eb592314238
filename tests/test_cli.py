"""The ``beetle-sim`` command line: JSON last line, files written, clear errors."""

import csv
import json
import subprocess
import sys

import pytest

from beetle_sim.experiments.cli import main

EXE = [sys.executable, "-m", "beetle_sim.experiments.cli"]


def _last_json(stdout: str) -> dict:
    return json.loads(stdout.strip().splitlines()[-1])


def test_walk_writes_trajectory_and_plot(tmp_path):
    out = tmp_path / "walk"
    done = subprocess.run(
        [*EXE, "walk", "--seconds", "3", "--seed", "2", "--out", str(out), "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    result = _last_json(done.stdout)
    assert {"mean_speed_mm_s", "heading_drift_deg_per_s", "distance_mm"} <= set(result)
    assert "walked" in done.stdout and "mm/s" in done.stdout
    rows = list(csv.DictReader((out / "trajectory.csv").open()))
    assert list(rows[0]) == ["time_s", "x_mm", "y_mm", "heading_deg", "speed_mm_s"]
    assert len(rows) == 300  # 100 Hz, the motion-capture rate
    assert float(rows[-1]["time_s"]) == pytest.approx(3.0)
    assert (out / "path.png").stat().st_size > 10_000


def test_walk_rejects_out_of_range_drive(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        main(["walk", "--forward", "3", "--out", str(tmp_path)])
    assert err.value.code == 2
    assert "Drive.forward must be in [-1.0, 1.0], got 3.0" in capsys.readouterr().err


def test_bench_reports_real_time_factors(capsys):
    main(["bench", "--seconds", "0.5", "--repeats", "1", "--ray-beetles", "2", "--json"])
    result = _last_json(capsys.readouterr().out)
    assert result["ray_beetles"] == 2 and result["ray_scaling"] > 0 and result["ray_scaling_tasks"] > 0
    assert result["thread_scaling"] > 0  # the baseline beside it, measured in the same run
    assert result["bare_rtf"] > 0 and result["walk_rtf"] > 0 and result["env_rtf"] > 0
    assert result["env_steps_per_s"] > 0 and result["reduced_env_rtf"] > 0 and result["reduced_single_env_rtf"] > 0
    assert 0 < result["walk_vs_bare"] < 1.2  # the CPG costs time on top of bare stepping
    assert result["physics_batched_rtf"] > 0 and result["bare_batched_rtf"] > 0


def test_bench_runs_on_either_decision_clock(capsys):
    from beetle_sim.experiments.bench import run_bench

    assert run_bench(0.2, 1, "fixed")["decision_clock"] == "fixed"
    with pytest.raises(SystemExit) as err:
        main(["bench", "--decision-clock", "sideways"])
    assert err.value.code == 2 and "invalid choice: 'sideways'" in capsys.readouterr().err


def test_build_assets_writes_the_exports(tmp_path, capsys):
    main(["build-assets", "--out", str(tmp_path), "--json"])
    result = _last_json(capsys.readouterr().out)
    assert sorted(p.rsplit("/", 1)[-1] for p in result["written"]) == ["beetle.xml", "scene.xml"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "--beetle-id", "-1"], "argument --beetle-id: must be an integer in [0, 9999], got -1"),
        (["run", "--kp", "nan"], "--kp must be in (0, 10], got nan"),
        (["compare", "results/sweep_pcontroller", "results/sweep_fixed", "--kp", "nan"], "--kp must be in (0, 10]"),
        (["profile", "--param", "wander_yaw_sd_deg_s=", "--out", "OUT"], "needs one or more finite values"),
        (["profile", "--param", "wander_yaw_sd_deg_s=1", "--beetles", "100000000", "--out", "OUT"], "--beetles"),
        (["fit", "--beetles", "100000000", "--out", "OUT/fit.json"], "--beetles must be in [10, 100000]"),
        (["train", "--set", "gamma=5", "--out", "OUT"], "--set gamma must be in [0, 1], got '5'"),
        (["train", "--set", "n_steps=0", "--out", "OUT"], "--set n_steps must be in [2, 1e+06]"),
        (["train", "--set", "batch_size=5000", "--out", "OUT"], "--set batch_size must be at most n_steps x --envs"),
        (["train", "--seed", "-1", "--out", "OUT"], "argument --seed: must be an integer in [0,"),
        (["characterize", "--seed", "-1", "--out", "OUT"], "argument --seed: must be an integer in [0,"),
        (["characterize", "--population", "-1", "--out", "OUT"], "argument --population: must be an integer"),
        (["characterize", "--beetles", "0", "--out", "OUT"], "argument --beetles: must be an integer in [1, 10000]"),
        (["walk", "--seed", "-1", "--out", "OUT"], "argument --seed: must be an integer in [0,"),
        (["fit", "--seed", "-1", "--out", "OUT/fit.json"], "argument --seed: must be an integer in [0,"),
        (["calibrate", "--seed", "-1", "--out", "OUT/map.json"], "argument --seed: must be an integer in [0,"),
        (["profile", "--param", "wander_yaw_sd_deg_s=1", "--seed", "-1", "--out", "OUT"], "argument --seed"),
        (["sweep", "--population-seed", "-1", "--out", "OUT"], "argument --population-seed: must be an integer"),
        (["sweep", "--controller", "fixed", "--fixed-hz", "99", "--out", "OUT"], "--fixed-hz must be in [10, 40]"),
        (["sweep", "--lookahead-mm", "nan", "--out", "OUT"], "argument --lookahead-mm: must be a number in [1, 1000]"),
        (["sweep", "--steer-threshold-deg", "200", "--out", "OUT"], "argument --steer-threshold-deg: must be a n"),
        (["run", "--t-update", "0", "--out", "OUT"], "argument --t-update: must be a number in [0.5, 60], got 0"),
        (["run", "--lookahead-mm", "0", "--out", "OUT"], "argument --lookahead-mm: must be a number in [1, 1000]"),
        (["render", "--steer-threshold-deg", "-5", "--out", "OUT/t.mp4"], "argument --steer-threshold-deg: must"),
        (["render", "--beetle-id", "-1", "--out", "OUT/t.mp4"], "argument --beetle-id: must be an integer in [0,"),
        (["render", "--max-time", "-1", "--out", "OUT/t.mp4"], "argument --max-time: must be a number in [1, 3600]"),
        (["validate-reduced", "--characterize-beetles", "0", "--out", "OUT"], "argument --characterize-beetles"),
        (["validate-reduced", "--set", "antenna_miss_probability=2", "--out", "OUT"], "antenna_miss_probability must"),
        (["sweep", "--set", "antenna_miss_probability=2", "--out", "OUT"], "antenna_miss_probability must be in [0"),
        (["profile", "--param", "wander_yaw_sd_deg_s=-1", "--out", "OUT"], "--param wander_yaw_sd_deg_s=-1: Resp"),
        (["profile", "--param", "wander_yaw_sd_deg_s=1", "--with", "wander_tau_s=-1", "--out", "OUT"], "--with wan"),
        (["profile", "--param", "wander_yaw_sd_deg_s=1", "--turn-window", "0", "--out", "OUT"], "--turn-window: "),
    ],
)
def test_nonsense_is_refused_naming_the_flag(tmp_path, capsys, argv, message):
    argv = [a.replace("OUT", str(tmp_path / "out")) for a in argv]
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # refused before anything was written


@pytest.mark.parametrize(
    "argv",
    [
        ["run"],
        ["walk", "--seconds", "1"],
        ["sweep"],
        ["evaluate", "--policy", "assets/policies/ppo_sine_path.zip"],
        ["characterize"],
        ["train"],
        ["profile", "--param", "wander_yaw_sd_deg_s=1"],
        ["validate-reduced"],
        ["compare", "results/sweep_pcontroller", "results/sweep_fixed"],
    ],
    ids=lambda argv: argv[0],
)
def test_an_out_that_is_a_file_is_refused_in_one_line(tmp_path, capsys, argv):
    target = tmp_path / "a_file"
    target.write_text("keep me")
    with pytest.raises(SystemExit) as exit_info:
        main([*argv, "--out", str(target)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument --out: {target} is a file, not a folder" in err and "Traceback" not in err
    assert target.read_text() == "keep me"


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--out", "X"],
        ["walk", "--out", "X"],
        ["sweep", "--out", "X"],
        ["evaluate", "--policy", "assets/policies/ppo_sine_path.zip", "--out", "X"],
        ["characterize", "--out", "X"],
        ["train", "--out", "X"],
        ["profile", "--param", "wander_yaw_sd_deg_s=1", "--out", "X"],
        ["validate-reduced", "--out", "X"],
        ["compare", "results/sweep_pcontroller", "results/sweep_fixed", "--out", "X"],
        ["build-assets", "--out", "X"],
        ["fit", "--out", "X/fit.json"],
        ["calibrate", "--out", "X/map.json"],
        ["render", "--out", "X/t.mp4"],
    ],
    ids=lambda argv: argv[0],
)
def test_an_out_that_cannot_be_made_is_refused_in_one_line(tmp_path, capsys, argv):
    blocker = tmp_path / "a_file"
    blocker.write_text("keep me")
    with pytest.raises(SystemExit) as exit_info:
        main([a.replace("X", str(blocker / "sub")) for a in argv])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument --out: {blocker}" in err and "is a file" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"] and blocker.read_text() == "keep me"


@pytest.mark.parametrize(
    "argv", [["fit", "--out", "X"], ["calibrate", "--out", "X"], ["render", "--out", "X"]], ids=lambda a: a[0]
)
def test_a_file_out_that_is_a_folder_is_refused_in_one_line(tmp_path, capsys, argv):
    with pytest.raises(SystemExit) as exit_info:
        main([a.replace("X", str(tmp_path)) for a in argv])
    assert exit_info.value.code == 2
    assert f"argument --out: {tmp_path} is a folder, not a file" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_render_refuses_a_negative_seed_by_name(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["render", "--seed", "-1", "--out", str(tmp_path / "t.mp4")])
    assert "argument --seed: must be an integer in [0," in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["evaluate", "--policy", "ZIP", "--backend", "reduced", "--out", "OUT"],
        ["run", "--controller", "policy", "--policy", "ZIP", "--backend", "reduced", "--out", "OUT"],
    ],
    ids=lambda argv: argv[0],
)
@pytest.mark.parametrize("content", [b"not a zip", b"PK\x03\x04truncated"], ids=["text", "truncated"])
def test_a_corrupt_policy_zip_is_refused_in_one_line(tmp_path, capsys, argv, content):
    archive = tmp_path / "policy.zip"
    archive.write_bytes(content)
    argv = [a.replace("ZIP", str(archive)).replace("OUT", str(tmp_path / "out")) for a in argv]
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f"policy file {archive} is not a stable-baselines3 archive" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("content", ["{not json", "[1, 2]", '{"config": 3}'], ids=["syntax", "list", "fields"])
def test_a_malformed_sweep_json_is_refused_in_one_line(tmp_path, capsys, content):
    out = tmp_path / "sweep"
    out.mkdir()
    (out / "sweep.json").write_text(content)
    with pytest.raises(SystemExit) as exit_info:
        main(["sweep", "--beetles", "1", "--trials", "1", "--backend", "reduced", "--out", str(out)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f"{out / 'sweep.json'}: not a sweep's metadata" in err and len(err.splitlines()) == 1
    assert sorted(p.name for p in out.iterdir()) == ["sweep.json"] and (out / "sweep.json").read_text() == content
