"""The replication protocol and the resumable sweep."""

import collections
import contextlib
import io
import json
import pathlib
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from beetle_sim.envs import Path
from beetle_sim.experiments import figures
from beetle_sim.experiments.analysis import outcome_counts
from beetle_sim.experiments.cli import main
from beetle_sim.experiments.protocol import (
    PAIRS,
    SweepConfig,
    TrialBatch,
    design,
    unilateral_run_positions,
)
from beetle_sim.experiments.sweep import exclusive, read_records, record_file, run_sweep
from beetle_sim.model_files import assets_dir
from beetle_sim.profiles import load_profile

EXE = [sys.executable, "-m", "beetle_sim.experiments.cli"]
SMALL = ["--beetles", "2", "--trials", "3"]


def test_design_balances_pairs_and_alternates_direction():
    specs = design(SweepConfig())
    counts = collections.Counter((s.kp, s.t_update) for s in specs)
    assert len(specs) == 228 and set(counts) == set(PAIRS)
    assert max(counts.values()) - min(counts.values()) <= 1
    for s in specs:
        assert s.reverse == bool(s.trial % 2)
    assert design(SweepConfig()) == specs
    assert design(SweepConfig(seed=1)) != specs


def test_a_unilateral_run_is_broken_by_other_stimuli():
    left = {"kind": "antenna", "side": "left"}
    right = {"kind": "antenna", "side": "right"}
    elytra = {"kind": "elytra", "side": ""}
    assert max(unilateral_run_positions([left] * 4 + [right] + [left] * 2)) == 4
    assert max(unilateral_run_positions([left] * 3 + [elytra] + [left] * 3)) == 3
    assert unilateral_run_positions([]) == []
    assert unilateral_run_positions([left, left, right, elytra, right, right, left]) == [1, 2, 1, 0, 1, 2, 1]


def test_outcome_counts_split_each_ending_by_exclusion():
    records = [
        {"outcome": "reached", "exclusion": None},
        {"outcome": "left_floor", "exclusion": "unilateral"},
        {"outcome": "left_floor", "exclusion": None},
        {"outcome": "timeout", "exclusion": "marker_loss"},
    ]
    counts = outcome_counts(records)
    assert counts["reached"] == {"analysed": 1, "unilateral": 0, "marker_loss": 0}
    assert counts["left_floor"] == {"analysed": 1, "unilateral": 1, "marker_loss": 0}
    assert counts["timeout"]["marker_loss"] == 1 and sum(counts["unstable"].values()) == 0
    assert sum(sum(c.values()) for c in counts.values()) == len(records)


def test_tracking_error_is_area_over_length():
    path = Path([[-100.0, 0.0], [100.0, 0.0]])
    on = np.stack([np.linspace(-100, 100, 201), np.zeros(201)], axis=1)
    assert path.area_between(on) == pytest.approx(0.0)
    offset = on + np.array([0.0, 7.0])
    assert path.area_between(offset) / path.length_mm == pytest.approx(7.0)


def _sweep_here(out) -> None:
    """The SMALL sweep into ``out`` in this process (``--workers 1``): run, or resumed (its
    table is what the tests compare: no figures)."""
    assert main(["sweep", *SMALL, "--workers", "1", "--no-figures", "--out", str(out)]) == 0


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    """The SMALL sweep run whole, in this process (``--workers 1``), with its ``--json`` result:
    the reference the interrupted runs must end with, and the outputs a sweep writes."""
    out = tmp_path_factory.mktemp("small") / "sweep"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        main(["sweep", *SMALL, "--workers", "1", "--out", str(out), "--json"])
    return out, json.loads(printed.getvalue().strip().splitlines()[-1])


def test_interrupted_sweep_resumes_to_the_same_table(tmp_path, small_sweep):
    """A sweep killed mid-run (SIGKILL, a torn last line) resumes to the table of a whole run.
    In one process: a killed Ray sweep is the cluster's test (tests/test_cluster.py), Ctrl-C on
    embedded Ray the next one."""
    whole, broken = small_sweep[0], tmp_path / "broken"
    proc = subprocess.Popen(
        [*EXE, "sweep", *SMALL, "--workers", "1", "--out", str(broken)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 120
    while time.time() < deadline and not any(
        record_file(broken, b).is_file() and record_file(broken, b).read_text().count("\n") >= 1 for b in (0, 1)
    ):
        time.sleep(0.2)
    proc.kill()  # interrupted mid-sweep
    proc.wait()
    done = sum(record_file(broken, b).read_text().count("\n") for b in (0, 1) if record_file(broken, b).is_file())
    assert 1 <= done < 6
    # A kill can leave a torn last line: the resume drops it and reruns that trial.
    with record_file(broken, 0).open("a") as f:
        f.write('{"beetle": 0, "trial": 9')
    _sweep_here(broken)
    assert (broken / "table_s2.csv").read_text() == (whole / "table_s2.csv").read_text()
    lines = [json.loads(x) for b in (0, 1) for x in record_file(broken, b).read_text().splitlines()]
    assert [(r["beetle"], r["trial"]) for r in lines] == [(b, k) for b in (0, 1) for k in range(3)]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_stops_a_ray_sweep_cleanly_and_it_resumes(tmp_path, small_sweep):
    """SIGINT mid-sweep on embedded Ray: exit 130 with the resume hint within seconds, Ray's
    processes gone; the rerun ends with the table of an uninterrupted run."""
    from tests.conftest import _descendants, interruptible
    from tests.test_characterize import _alive

    whole, broken = small_sweep[0], tmp_path / "broken"
    args = [*EXE, "sweep", *SMALL, "--workers", "2", "--out", str(broken)]
    proc = subprocess.Popen(
        args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, preexec_fn=interruptible
    )
    deadline = time.time() + 120
    while time.time() < deadline and not (record_file(broken, 0).is_file() or record_file(broken, 1).is_file()):
        time.sleep(0.05)
    below = dict(_descendants(proc.pid))
    assert any(cmd.startswith("ray::") for cmd in below.values()), "no Ray worker ran"
    started = time.time()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "rerun the same command to resume" in err
    assert time.time() - started < 10.0
    deadline = time.time() + 10.0
    while time.time() < deadline and any(_alive(pid) for pid in below):
        time.sleep(0.1)
    assert not [cmd for pid, cmd in below.items() if _alive(pid)]
    _sweep_here(broken)  # resumed in this process: the table does not depend on the workers
    assert (broken / "table_s2.csv").read_text() == (whole / "table_s2.csv").read_text()


def test_rerun_with_other_arguments_is_refused(tmp_path, tiny_default, capsys):
    out = _finished_tiny(tiny_default, tmp_path)
    with pytest.raises(SystemExit):
        main([*TINY, "--seed", "5", "--out", str(out)])
    assert "holds a sweep with other arguments" in capsys.readouterr().err


def test_sweep_writes_every_output(small_sweep):
    out, result = small_sweep
    header = (out / "table_s2.csv").read_text().splitlines()[0]
    reference = next(x for x in (assets_dir() / "table_s2_navigation.csv").open() if not x.startswith("#"))
    reference = reference.strip()
    assert header == reference
    for name in ("comparison.md", "report.md", *figures.FILES.values(), "summary.json"):
        assert (out / name).stat().st_size > 0, name
    drawn = [pathlib.PurePath(f).name for f in result["figures"]]
    assert drawn == list(figures.FILES.values())  # the names --no-figures removes
    # the published names (the README and results/ link to them)
    stems = (
        "fig2d_trajectories fig3a_pairs fig3b_e_bars fig3f_frequencies figs4_turning_distance_speed figs5_attenuation"
    )
    assert [pathlib.PurePath(f).stem for f in drawn] == stems.split()
    report = (out / "report.md").read_text()
    assert load_profile("calibrated").describe() in report  # the default profile, its fit and what it saw
    assert f"profile `calibrated` on `{load_profile('calibrated').fit}` (saw: Table S1" in report
    assert "Table S2 (all nine cells)" in report
    assert "Assumed parameters" in report and "## The responses inside the navigations" in report
    records = [r for f in sorted((out / "records").glob("*.jsonl")) for r in read_records(f)]
    for outcome, c in outcome_counts(records).items():
        assert f"| {outcome} | {c['analysed']} | {c['unilateral']} | {c['marker_loss']} |" in report
    assert {"table_s2", "findings", "exclusions", "overall_success_pct", "responses"} <= set(result)
    assert result["responses"]["table_s1_match"]["bins"] == 8


def test_sensitivity_run_tabulates_each_variant_and_marks_it(tmp_path, capsys):
    out = tmp_path / "sweep"
    args = ["sweep", "--beetles", "2", "--trials", "2", "--workers", "1", "--backend", "reduced"]
    args += ["--population-seed", "3"]
    main([*args, "--vary", "wander_yaw_sd_deg_s=16", "--out", str(out), "--json"])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["config"]["population_seed"] == 3
    table = (out / "sensitivity.md").read_text()
    rows = [line for line in table.splitlines() if line.startswith("| ") and not line.startswith("| Parameter")]
    assert [r.split(" | ")[0] for r in rows] == [
        "| (profile calibrated)",
        "| wander_yaw_sd_deg_s",
        "| (paper, 2.5 and Table S2)",
    ]
    e = result["sensitivity"][0]["exclusions"]
    assert f"| {e['analysed']} | {e['analysed'] - e['successes']} | {e['unilateral']} | {e['marker_loss']} |" in rows[1]
    sub = (out / "vary" / "wander_yaw_sd_deg_s=16" / "report.md").read_text()
    assert "| `wander_yaw_sd_deg_s` | 16.0 (varied) |" in sub
    assert "Not drawn in this run" in sub and not list((out / "vary").rglob("*.png"))  # by default
    assert len(list(out.glob("*.png"))) == len(result["figures"]) == 6  # the main sweep's are drawn
    wander = load_profile("calibrated").overrides["wander_yaw_sd_deg_s"]
    assert f"| `wander_yaw_sd_deg_s` | {wander!r} (profile calibrated) |" in (out / "report.md").read_text()


def test_bad_seeds_are_refused_by_name():
    with pytest.raises(ValueError, match=r"--population-seed must be an integer in \[0, .*got -1"):
        SweepConfig(population_seed=-1)
    with pytest.raises(ValueError, match="--seed must be an integer"):
        SweepConfig(seed=-2)


def test_run_command_reports_one_trial(tmp_path, capsys):
    main(
        [
            "run",
            "--controller",
            "pcontroller",
            "--kp",
            "0.5",
            "--t-update",
            "1.0",
            "--beetle-id",
            "3",
            "--seed",
            "0",
            "--out",
            str(tmp_path),
            "--json",
        ]
    )
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert {"success", "tracking_error_mm", "navigation_time_s", "control_effort"} <= set(result)
    assert (tmp_path / "trajectory.png").stat().st_size > 10_000


def test_run_takes_the_controllers_settings(tmp_path):
    """``run`` takes the sweep's P-controller settings: a lower steering threshold steers at
    smaller errors, so the same trial gets more antenna stimuli; the trial record is otherwise
    the sweep's (the same trial at the defaults is unchanged by the flags' existence)."""

    def trial(*flags):
        out = tmp_path / "_".join(flags or ("default",))
        main(["run", "--backend", "reduced", "--beetle-id", "2", "--seed", "1", *flags, "--out", str(out)])
        return json.loads((out / "trial.json").read_text())

    default = trial()
    explicit = trial("--steer-threshold-deg", "25", "--lookahead-mm", "60")
    assert _without_wall(explicit) == _without_wall(default)
    tight = trial("--steer-threshold-deg", "5")
    assert len(tight["frequencies_hz"]) > len(default["frequencies_hz"])
    assert trial("--lookahead-mm", "20")["trajectory_xy"] != default["trajectory_xy"]


def _without_wall(record: dict) -> dict:
    return {k: v for k, v in record.items() if k != "wall_s"}


def test_a_batched_trial_is_the_trial_run_alone():
    """Beetles stepped together (physics bodies on two threads, halves interleaved) give every
    record exactly as the same beetle gives it alone, one trial at a time."""
    config = SweepConfig(beetles=3, trials=2)
    specs = design(config)
    work = [([s for s in specs if s.beetle == b], None) for b in range(3)]
    together: list[dict] = []
    batch = TrialBatch(config, slots=3, threads=2)
    try:
        together.extend(batch.records(work))
    finally:
        batch.close()
    alone: list[dict] = []
    single = TrialBatch(config, slots=1, threads=1)
    try:
        for item in work:
            alone.extend(single.records([item]))
    finally:
        single.close()
    key = lambda r: (r["beetle"], r["trial"])  # noqa: E731
    assert len(together) == 6
    for a, b in zip(sorted(together, key=key), sorted(alone, key=key), strict=True):
        a, b = _without_wall(a), _without_wall(b)
        assert a.keys() == b.keys()
        for name in a:
            # numpy's vectorised sin/cos/arctan2 may differ in the last bit between array
            # lengths (the capture filter's batch): equal to 1e-12, everything else exactly.
            if isinstance(a[name], float):
                assert a[name] == pytest.approx(b[name], rel=1e-12, abs=1e-12), (key(a), name)
            else:
                assert a[name] == b[name], (key(a), name)


def test_a_second_sweep_into_a_running_sweeps_folder_is_refused(tmp_path):
    out = tmp_path / "sweep"
    out.mkdir()
    with exclusive(out), pytest.raises(ValueError, match="another sweep is running"):
        run_sweep(SweepConfig(beetles=1, trials=1, backend="reduced"), out)


def _strict_json(text: str):
    """Parse as JSON proper: bare NaN or Infinity are refused."""

    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


TINY = ["sweep", "--beetles", "1", "--trials", "2", "--backend", "reduced", "--workers", "1"]


def _refusal(capsys, argv) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code != 0
    return capsys.readouterr().err


def test_a_duplicated_record_line_is_refused_by_file_and_line(tmp_path, tiny_default, capsys):
    out = _finished_tiny(tiny_default, tmp_path)
    path = record_file(out, 0)
    first = path.read_text().splitlines()[0]
    path.write_text(first + "\n" + path.read_text())  # trial 0 twice: the table would count it twice
    err = _refusal(capsys, [*TINY, "--out", str(out)])
    assert f"{path}:2" in err and "duplicated or misplaced" in err


def test_records_of_another_configuration_are_refused_without_the_metadata(tmp_path, tiny_default, capsys):
    out = _finished_tiny(tiny_default, tmp_path)
    (out / "sweep.json").unlink()
    err = _refusal(capsys, [*TINY, "--seed", "5", "--out", str(out)])
    assert f"{record_file(out, 0)}:1" in err and "another configuration" in err


def test_records_written_under_other_model_files_are_refused(tmp_path, tiny_default, capsys, monkeypatch):
    from beetle_sim.experiments import protocol

    out = _finished_tiny(tiny_default, tmp_path)
    (out / "sweep.json").unlink()  # the records alone must say it: the response was refitted since
    monkeypatch.setattr(protocol, "simulation_files_sha256", lambda: "0" * 64)
    err = _refusal(capsys, [*TINY, "--out", str(out)])
    assert f"{record_file(out, 0)}:1" in err and "profile or set of model files" in err


def test_a_bad_line_mid_file_is_refused_not_dropped_with_what_follows(tmp_path, tiny_default, capsys):
    out = _finished_tiny(tiny_default, tmp_path)
    path = record_file(out, 0)
    lines = path.read_text().splitlines()
    path.write_text(lines[0][:-5] + "\n" + lines[1] + "\n")
    err = _refusal(capsys, [*TINY, "--out", str(out)])
    assert f"{path}:1" in err and "corrupt" in err
    assert path.read_text().count("\n") == 2  # nothing rewritten


def test_set_changes_parameters_together_and_vary_adds_to_them(tmp_path, capsys):
    out = tmp_path / "sweep"
    sets = ["--set", "escape_rate_per_s=0", "--set", "freeze_wake_probability=0"]
    args = [*TINY, "--profile", "calibrated", *sets, "--vary", "rest_activity=0.1", "--no-figures"]
    main([*args, "--out", str(out), "--json"])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["config"]["response_overrides"] == {"escape_rate_per_s": 0.0, "freeze_wake_probability": 0.0}
    report = (out / "report.md").read_text()
    assert (
        "| `escape_rate_per_s` | 0.0 (varied) |" in report and "| `freeze_wake_probability` | 0.0 (varied) |" in report
    )
    assert "| (profile calibrated, with --set) |" in (out / "sensitivity.md").read_text()
    sub = json.loads((out / "vary" / "rest_activity=0.1" / "sweep.json").read_text())["config"]
    assert sub["response_overrides"] == {"escape_rate_per_s": 0.0, "freeze_wake_probability": 0.0, "rest_activity": 0.1}


def test_a_refused_sweep_leaves_no_folder_behind(tmp_path, capsys):
    out = tmp_path / "sweep"
    err = _refusal(capsys, [*TINY, "--vary", "wander_yaw_sd_deg_s=8,-5", "--out", str(out)])
    assert "--vary wander_yaw_sd_deg_s=-5" in err and "[0.0, 200.0]" in err
    assert not out.exists()
    _refusal(capsys, [*TINY, "--vary", "no_such_param=1", "--out", str(out)])
    assert not out.exists()
    err = _refusal(capsys, [*TINY, "--set", "freeze_wake_probability=1.5", "--out", str(out)])
    assert "freeze_wake_probability" in err and "1.5" in err and "[0.0, 1.0]" in err
    assert "one value per parameter" in _refusal(capsys, [*TINY, "--set", "rest_activity=0.1,0.2", "--out", str(out)])
    assert not out.exists()
    (tmp_path / "a_file").write_text("")
    assert "is a file" in _refusal(capsys, [*TINY, "--out", str(tmp_path / "a_file")])


def test_sweep_outputs_are_strict_json(tmp_path, capsys):
    out = tmp_path / "sweep"
    main([*TINY, "--no-figures", "--out", str(out), "--json"])  # one beetle: the per-pair statistics are undefined
    printed = capsys.readouterr().out.strip().splitlines()[-1]
    for text in (printed, (out / "summary.json").read_text(), (out / "sweep.json").read_text()):
        _strict_json(text)
    assert "NaN" not in (out / "summary.json").read_text()
    assert any(v is None for v in _flatten(_strict_json(printed)))  # undefined figures are null


def _flatten(value):
    if isinstance(value, dict):
        for v in value.values():
            yield from _flatten(v)
    elif isinstance(value, list):
        for v in value:
            yield from _flatten(v)
    else:
        yield value


def test_the_sweep_prints_table_s2_beside_the_papers(tmp_path, capsys):
    main([*TINY, "--no-figures", "--out", str(tmp_path / "sweep")])
    out = capsys.readouterr().out
    assert "success % sim/paper" in out and "track err mm sim/paper" in out
    import re

    rows = re.findall(r"^\s+(1\.0|1\.5|2\.0)\s+(0\.25|0\.50|0\.75)\s+\d+\s", out, re.M)
    assert len(rows) == 9  # every Kp x t_update pair, simulated beside the paper's


@pytest.fixture(scope="module")
def tiny_default(tmp_path_factory):
    """The tiny sweep at the controller's defaults, for the tests that change one setting."""
    out = tmp_path_factory.mktemp("tiny") / "default"
    main([*TINY, "--out", str(out)])
    return out


def _finished_tiny(tiny_default, tmp_path):
    """A copy of the finished tiny sweep's folder, for a test to damage and rerun."""
    return shutil.copytree(tiny_default, tmp_path / "sweep")


def _tiny_with(tmp_path, *flags) -> tuple[dict, str]:
    """The tiny sweep with ``flags``: its configuration and its report (no figures)."""
    out = tmp_path / "changed"
    main([*TINY, *flags, "--no-figures", "--out", str(out)])
    return json.loads((out / "sweep.json").read_text())["config"], (out / "report.md").read_text()


def test_the_look_ahead_reaches_the_controller_and_the_report(tmp_path, tiny_default):
    """``--lookahead-mm`` (an open point of the paper): the P-controller chases a carrot on that
    circle, so the trials change; the configuration and the report say which radius ran."""
    from beetle_sim.experiments.protocol import SweepConfig

    config, report_text = _tiny_with(tmp_path, "--lookahead-mm", "25")
    assert config["lookahead_mm"] == 25.0
    assert "**Look-ahead: 25 mm**" in report_text
    assert "**Look-ahead:" not in (tiny_default / "report.md").read_text()
    assert (tmp_path / "changed" / "table_s2.csv").read_text() != (tiny_default / "table_s2.csv").read_text()
    with pytest.raises(ValueError, match=r"--lookahead-mm must be in \[1, 1000\] mm, got 0.5"):
        SweepConfig(lookahead_mm=0.5)


def test_the_steering_threshold_reaches_the_controller_and_the_report(tmp_path, tiny_default):
    """``--steer-threshold-deg`` (the paper's 25°, a sensitivity knob): below it the controller
    sends the elytra, so a smaller one steers more often; the report says which one ran."""
    from beetle_sim.experiments.protocol import SweepConfig

    config, report_text = _tiny_with(tmp_path, "--steer-threshold-deg", "10")
    assert config["steer_threshold_deg"] == 10.0
    assert "**Steering threshold: 10°**" in report_text
    assert "**Steering threshold:" not in (tiny_default / "report.md").read_text()

    def antenna_share(folder):  # antenna stimuli over all stimuli (control effort counts both)
        records = read_records(record_file(folder, 0))
        return sum(len(r["frequencies_hz"]) for r in records) / sum(r["control_effort"] for r in records)

    assert antenna_share(tmp_path / "changed") > antenna_share(tiny_default)
    with pytest.raises(ValueError, match=r"--steer-threshold-deg must be in \[0, 180\] degrees, got -1"):
        SweepConfig(steer_threshold_deg=-1.0)


def test_a_sweep_runs_at_posterior_draws_and_pools_them(tmp_path, capsys):
    """``--posterior-draws 2``: the sweep again at the posterior file's first two draws (the
    ``--set`` values on top), each a resumable sweep of its own, their records pooled as one
    experiment of twice the beetles, and a table of every run beside the paper's."""
    from beetle_sim.profiles import posterior_draws

    out = tmp_path / "sweep"
    args = [*TINY, "--trials", "3", "--set", "mislabel_fraction=0", "--posterior-draws", "2", "--out", str(out)]
    main([*args, "--json"])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    draws = posterior_draws("calibrated", 2)
    assert draws[0] != draws[1]
    for k, draw in enumerate(draws):
        config = json.loads((out / "posterior" / f"draw_{k:03d}" / "sweep.json").read_text())["config"]
        assert config["response_overrides"] == {**draw, "mislabel_fraction": 0.0}
        assert config["seed"] == 0 and config["population_seed"] == 0  # the point estimate's trials
    assert result["posterior"]["pooled"]["exclusions"]["trials"] == 2 * 3
    table = (out / "posterior.md").read_text()
    labels = [
        line.split(" | ")[0] for line in table.splitlines() if line.startswith("| (") or line.startswith("| post")
    ]
    assert labels == [
        "| (profile calibrated: the point estimate)",
        "| posterior draw 0",
        "| posterior draw 1",
        "| (posterior: 2 draws pooled)",
        "| (paper, 2.5 and Table S2)",
    ]
    assert "draws 0-1 of calibrated_posterior.csv" in (out / "posterior" / "pooled" / "report.md").read_text()
    assert not list((out / "posterior").glob("draw_*/*.png")) and list((out / "posterior" / "pooled").glob("*.png"))
    main([*args, "--variant-figures"])  # everything resumes: no trial runs again; the draws' figures drawn
    assert "posterior: 2 draws" in capsys.readouterr().out
    assert all(len(read_records(f)) == 3 for f in (out / "posterior").glob("draw_*/records/*.jsonl"))
    for k in range(2):
        assert len(list((out / "posterior" / f"draw_{k:03d}").glob("*.png"))) == 6


def test_posterior_draws_are_refused_by_name_where_there_are_none_or_too_many(tmp_path, capsys, monkeypatch):
    from beetle_sim import profiles

    out = tmp_path / "sweep"
    err = _refusal(capsys, [*TINY, "--profile", "s1", "--posterior-draws", "2", "--out", str(out)])
    assert "profile 's1' has no posterior" in err and "s1_posterior.csv" in err
    err = _refusal(capsys, [*TINY, "--posterior-draws", "99999", "--out", str(out)])
    assert "--posterior-draws must be in [1, " in err and "got 99999" in err
    err = _refusal(capsys, [*TINY, "--posterior-draws", "2", "--vary", "rest_activity=0.1", "--out", str(out)])
    assert "--posterior-draws and --vary" in err
    broken = tmp_path / "calibrated_posterior.csv"
    monkeypatch.setattr(profiles, "posterior_path", lambda name: broken)
    broken.write_text("yaw_rate_scale,rest_activity\n1.2,oops\n")
    err = _refusal(capsys, [*TINY, "--posterior-draws", "1", "--out", str(out)])
    assert str(broken) in err and "not a posterior file" in err
    broken.write_text("yaw_rate,rest_activity\n1.2,0.3\n")
    err = _refusal(capsys, [*TINY, "--posterior-draws", "1", "--out", str(out)])
    assert str(broken) in err and "unknown model parameters ['yaw_rate']" in err
    broken.write_text("freeze_wake_probability\n0.5\n1.5\n")  # draw 1 outside its range: refused before any run
    err = _refusal(capsys, [*TINY, "--posterior-draws", "2", "--out", str(out)])
    assert f"posterior draw 1 of {broken}" in err and "freeze_wake_probability" in err and "[0.0, 1.0]" in err
    assert not out.exists()


def test_report_writes_a_finished_sweeps_outputs_again_from_its_records(tmp_path, tiny_default):
    """``beetle-sim report`` simulates nothing: from the records alone it writes the same table
    and report (saying it did, and which simulator ran the records); a folder whose records are
    from another simulator is reported with that said."""
    import shutil

    out = tmp_path / "sweep"
    shutil.copytree(tiny_default, out)
    table, body = (out / "table_s2.csv").read_text(), (out / "report.md").read_text().splitlines()
    for name in ("table_s2.csv", "report.md"):
        (out / name).unlink()
    assert main(["report", str(out)]) == 0
    assert (out / "table_s2.csv").read_text() == table
    text = (out / "report.md").read_text()
    assert "Written again from the records by `beetle-sim report`; they were simulated by this simulator." in text
    assert [line for line in text.splitlines() if "Written again" not in line] == body  # the invocation kept
    (out / "summary.json").unlink()  # without it there is no invocation to tell
    assert main(["report", str(out)]) == 0
    assert "the last invocation" not in (out / "report.md").read_text()
    assert json.loads((out / "summary.json").read_text())["table_s2"]
    # records of another simulator (as after an upgrade): reported, and said so
    meta = json.loads((out / "sweep.json").read_text())
    meta["digest"] = "0123456789abcdef"
    (out / "sweep.json").write_text(json.dumps(meta))
    path = record_file(out, 0)
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    path.write_text("".join(json.dumps({**r, "config_digest": "0123456789abcdef"}) + "\n" for r in lines))
    assert main(["report", str(out)]) == 0
    assert "simulated by another simulator (digest 0123456789abcdef" in (out / "report.md").read_text()
    assert (out / "table_s2.csv").read_text() == table


def test_no_figures_writes_the_tables_and_report_and_the_command_again_draws_them(tmp_path, tiny_default, capsys):
    """``--no-figures``: the same table and report, minus the figures (the report says so, and
    figures an earlier run left are removed, as they are not of these records). The flag is not
    part of the sweep's configuration: the command again without it resumes the finished sweep,
    runs no trial and draws them."""
    out = _finished_tiny(tiny_default, tmp_path)
    assert sorted(p.name for p in out.glob("*.png")) == sorted(figures.FILES.values())  # the finished sweep's
    records = record_file(out, 0).read_text()
    main([*TINY, "--no-figures", "--out", str(out), "--json"])
    printed = capsys.readouterr().out
    result = json.loads(printed.strip().splitlines()[-1])
    assert "report.md and no figures (--no-figures)" in printed
    assert result["figures"] == [] and result["trials_run"] == 0
    assert not list(out.glob("*.png"))
    assert (out / "table_s2.csv").read_text() == (tiny_default / "table_s2.csv").read_text()
    text = (out / "report.md").read_text()
    assert "Not drawn in this run (`--no-figures`" in text and "![fig2d_trajectories]" not in text
    main([*TINY, "--out", str(out), "--json"])
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["trials_run"] == 0
    assert sorted(p.name for p in out.glob("*.png")) == sorted(figures.FILES.values())
    assert "![fig2d_trajectories](fig2d_trajectories.png)" in (out / "report.md").read_text()
    assert record_file(out, 0).read_text() == records  # nothing simulated or rewritten
    err = _refusal(capsys, [*TINY, "--no-figures", "--variant-figures", "--out", str(tmp_path / "both")])
    assert "--variant-figures draws figures and --no-figures draws none" in err


def test_report_refuses_a_folder_that_is_not_a_finished_sweep(tmp_path, tiny_default, capsys):
    import shutil

    assert "not a sweep or evaluate output folder (no sweep.json)" in _refusal(capsys, ["report", str(tmp_path)])
    out = tmp_path / "sweep"
    shutil.copytree(tiny_default, out)
    path = record_file(out, 0)
    first, second = path.read_text().splitlines()
    path.write_text(first + "\n")
    assert "is unfinished (1 of 2 trials): finish it with the command that began it" in _refusal(
        capsys, ["report", str(out)]
    )
    path.write_text(first + "\n" + json.dumps({**json.loads(second), "config_digest": "other"}) + "\n")
    assert "written by another configuration" in _refusal(capsys, ["report", str(out)])
