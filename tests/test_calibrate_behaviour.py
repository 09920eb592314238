"""The behaviour calibration: declared data, resumable bank, held-out rows never seen."""

import json
from dataclasses import replace

import numpy as np
import pytest

from beetle_sim import jsonio
from beetle_sim.experiments import calibrate_behaviour as cb
from beetle_sim.experiments.cli import main
from beetle_sim.model_files import assets_dir


def test_the_declared_data_are_the_statistics_a_simulation_gives():
    targets = cb.load_targets()
    assert len(targets) == 9 * 6 + 16 + 3 and all(t["source"] for t in targets)
    stats = cb.simulate_unit((0, cb.prior_draws(0, 1)[0], 2))["stats"]
    # and Fig. 1F's elytra gain in the same navigations, which --data may declare
    assert set(stats) == {t["name"] for t in targets} | {"fig1f/elytra_gain_mm_s"}
    rows = {t["t_update_s"] for t in targets if t["name"].startswith("s2/")}
    assert rows == {1.0, 1.5, 2.0}


def test_prior_draws_extend_and_stay_in_their_brackets():
    names, low, high = cb.load_priors()
    assert cb.prior_draws(3, 5) == cb.prior_draws(3, 9)[:5]
    # A --free parameter, calibrated last, leaves the others' draws as a bank without it drew them.
    more = cb.calibrated_params(["elytra_miss_probability"])
    assert [{n: d[n] for n in cb.CALIBRATED} for d in cb.prior_draws(3, 9, more)] == cb.prior_draws(3, 9)
    for d in cb.prior_draws(3, 50):
        v = np.array([d[n] for n in names])
        assert np.all((v >= low) & (v <= high))


def test_a_log_uniform_prior_draws_and_weighs_its_bracket_uniformly_in_the_logarithm():
    """``--log-prior run_tau_s`` (0.2-10 s) draws it uniformly in its logarithm, so ln 5 / ln 50 =
    41 % of its draws are runs under 1 s (the uniform prior: 8 %), with every other parameter's
    draws unchanged; sbi's prior has the same density; a name that is not calibrated, named
    twice, or bracketed from 0 is refused by name."""
    import torch
    from scipy import stats

    names, low, high = cb.load_priors()
    log = cb.log_prior_params(names, ["run_tau_s"])
    assert log == ("run_tau_s",) and cb.log_prior_params(names) == ()
    tau = names.index("run_tau_s")
    uniform = np.array([[d[n] for n in names] for d in cb.prior_draws(0, 2000)])
    v = np.array([[d[n] for n in names] for d in cb.prior_draws(0, 2000, names, log)])
    assert np.array_equal(np.delete(v, tau, 1), np.delete(uniform, tau, 1))
    assert np.all((v >= low) & (v <= high))
    unit = np.log(v[:, tau] / low[tau]) / np.log(high[tau] / low[tau])
    assert np.allclose(unit, (uniform[:, tau] - low[tau]) / (high[tau] - low[tau]))  # the same uniform number
    assert stats.kstest(unit, "uniform").pvalue > 0.01
    assert abs(np.mean(v[:, tau] < 1.0) - np.log(5) / np.log(50)) < 0.03
    assert abs(np.mean(uniform[:, tau] < 1.0) - 0.8 / 9.8) < 0.03
    prior = cb.sbi_prior(low, high, np.isin(names, log))
    theta = torch.tensor(v[:6], dtype=torch.float32)
    theta[:, tau] = torch.tensor([0.3, 0.9, 2.0, 5.0, 9.0, float(np.nextafter(np.float32(10), np.float32(0)))])
    density = prior.log_prob(theta) + torch.log(theta[:, tau])  # flat in log(tau), up to its bracket's top
    assert torch.allclose(density, density[0], atol=1e-5)
    theta[:, tau] = torch.tensor([0.1, 0.19, 10.0, 11.0, 20.0, 100.0])
    assert torch.isinf(prior.log_prob(theta)).all()
    with pytest.raises(ValueError, match="--log-prior wings is not a calibrated parameter; they are: yaw_rate_scale"):
        cb.log_prior_params(names, ["wings"])
    with pytest.raises(ValueError, match="--log-prior must name a parameter once; got run_tau_s again"):
        cb.log_prior_params(names, ["run_tau_s", "run_tau_s"])
    with pytest.raises(ValueError, match=r"--log-prior freeze_rate_per_s: its bracket is \[0, 0\.0167\]"):
        cb.log_prior_params(names, ["freeze_rate_per_s"])


def test_a_bank_resumes_only_over_the_prior_draws_that_began_it(tmp_path):
    """A bank drawn with ``--log-prior`` is refused without it (and the other way round), and a
    line that is not the prior draw of this --seed (a bank begun under another seed) too."""
    log = ("run_tau_s",)
    theta = cb.prior_draws(0, 1, cb.CALIBRATED, log)[0]
    row = {"index": 0, "theta": theta, "stats": {}, "config_digest": cb.draw_config(theta, 0, 19).digest()}
    (tmp_path / "bank.jsonl").write_text(json.dumps({**row, "log_prior": list(log)}) + "\n")
    with pytest.raises(ValueError, match=r"drawn log-uniformly over run_tau_s, not none \(another --log-prior\)"):
        cb.run_bank(tmp_path, 1, 0, 19, ex=None)
    assert cb.run_bank(tmp_path, 1, 0, 19, ex=None, log=log) == [{**row, "log_prior": ["run_tau_s"]}]
    with pytest.raises(ValueError, match="draw 0 is not prior draw 0 of --seed 1"):
        cb.run_bank(tmp_path, 1, 1, 19, ex=None, log=log)
    (tmp_path / "bank.jsonl").write_text(json.dumps(row) + "\n")  # drawn uniformly
    with pytest.raises(ValueError, match="drawn log-uniformly over none, not run_tau_s"):
        cb.run_bank(tmp_path, 1, 0, 19, ex=None, log=log)


def test_a_bank_cut_mid_line_resumes_and_a_bad_line_inside_is_refused(tmp_path):
    path = tmp_path / "bank.jsonl"
    path.write_text('{"index": 0, "theta": {}, "stats": {}}\n{"index": 1, "th')
    assert [r["index"] for r in cb.read_bank(path)] == [0]
    path.write_text('{"index": 0}\nnot json\n{"index": 2}\n')
    with pytest.raises(ValueError, match=r"bank\.jsonl:2 is not a bank line"):
        cb.read_bank(path)


def test_a_bank_begun_under_another_configuration_is_refused(tmp_path):
    theta = cb.prior_draws(0, 1)[0]
    row = {"index": 0, "theta": theta, "stats": {}, "config_digest": cb.draw_config(theta, 0, 19).digest()}
    (tmp_path / "bank.jsonl").write_text(json.dumps(row) + "\n")
    with pytest.raises(ValueError, match="draw 0 was simulated under another configuration"):
        cb.run_bank(tmp_path, 1, 0, 2, ex=None)  # --beetles 2 now, 19 then
    assert cb.run_bank(tmp_path, 1, 0, 19, ex=None) == [row]  # the same simulator resumes


def test_free_parameters_are_the_prior_profiles_bracketed_ones_and_a_bank_keeps_its_own(tmp_path):
    assert cb.calibrated_params(["escape_speed_mm_s"]) == (*cb.CALIBRATED, "escape_speed_mm_s")
    with pytest.raises(ValueError, match="escape_speed_mm_s again"):
        cb.calibrated_params(["escape_speed_mm_s", "escape_speed_mm_s"])
    with pytest.raises(ValueError, match="yaw_rate_scale again"):
        cb.calibrated_params(["yaw_rate_scale"])
    with pytest.raises(ValueError, match=r"wings have no bracket in .*prior\.json.*with one: .*escape_speed_mm_s"):
        cb.calibrated_params(["wings"])
    theta = cb.prior_draws(0, 1)[0]
    row = {"index": 0, "theta": theta, "stats": {}, "config_digest": cb.draw_config(theta, 0, 19).digest()}
    (tmp_path / "bank.jsonl").write_text(json.dumps(row) + "\n")
    with pytest.raises(ValueError, match=r"draw 0 calibrates yaw_rate_scale, .*fraction, not .*escape_speed_mm_s"):
        cb.run_bank(tmp_path, 1, 0, 19, ex=None, params=cb.calibrated_params(["escape_speed_mm_s"]))


def test_a_bank_begun_under_another_prior_profile_is_refused(tmp_path, monkeypatch):
    from beetle_sim.experiments import protocol

    theta = cb.prior_draws(0, 1)[0]
    row = {"index": 0, "theta": theta, "stats": {}, "config_digest": cb.draw_config(theta, 0, 19).digest()}
    (tmp_path / "bank.jsonl").write_text(json.dumps(row) + "\n")
    original = protocol.load_profile

    def profiles(edited: str):
        """load_profile, with profile ``edited`` holding one value more than its file's."""
        changed = replace(original(edited), overrides={**original(edited).overrides, "freeze_deep_fraction": 0.4})
        return lambda name: changed if name == edited else original(name)

    monkeypatch.setattr(protocol, "load_profile", profiles("calibrated"))  # another calibration installed
    assert cb.run_bank(tmp_path, 1, 0, 19, ex=None) == [row]  # the bank simulates the prior: it resumes
    monkeypatch.setattr(protocol, "load_profile", profiles("prior"))  # prior.json edited since
    with pytest.raises(ValueError, match="model files, such as the prior profile's values"):
        cb.run_bank(tmp_path, 1, 0, 19, ex=None)


def test_each_held_out_row_is_predicted_by_a_posterior_that_never_saw_it(monkeypatch):
    seen = {}

    def fake_fit(bank, targets, seed, samples=2000, max_epochs=None, networks=1):
        held = {1.0, 1.5, 2.0} - {t["t_update_s"] for t in targets if t["t_update_s"] is not None}
        (row,) = held
        seen[row] = {t["name"] for t in targets}
        _, low, high = cb.load_priors()
        return np.tile((low + high) / 2, (20, 1)), 0.0

    def fake_predictive(ex, samples, params, draws, seed, beetles):
        return [{"stats": dict.fromkeys((t["name"] for t in cb.load_targets()), 1.0)}]

    monkeypatch.setattr(cb, "fit_posterior", fake_fit)
    monkeypatch.setattr(cb, "predictive", fake_predictive)
    bank = [{"theta": cb.prior_draws(0, 1)[0]}]  # the parameters it calibrates; the fit is faked
    rows, _ = cb.loro_rows(cb.load_targets(), bank, None, 0, 19, 1)
    assert len(rows) == 9
    for t_update, names in seen.items():
        assert not any(n.startswith(f"s2/{t_update:g}/") for n in names)
        assert any(n.startswith("s2/") for n in names) and "exclusions/unilateral" in names


def _small_calibration(
    tmp_path, monkeypatch, *extra, resume_with_cli=True, params=cb.CALIBRATED, log=(), rounds=1, cut_after=6, data=None
):
    """The command on a tiny bank (and ``rounds`` - 1 later rounds of ten posterior draws);
    then the bank cut as if interrupted after ``cut_after`` draws and resumed (by the command
    again, or by its bank and round steps alone), ending with the same lines."""
    from beetle_sim.executor import Executor

    monkeypatch.chdir(tmp_path)
    out = tmp_path / "cal"
    args = ["calibrate-behaviour", "--draws", "10", "--beetles", "1", "--predictive", "1", "--workers", "1", *extra]
    args += ["--rounds", str(rounds), "--round-draws", "10"]
    assert main([*args, "--out", str(out)]) == 0
    bank = (out / "bank.jsonl").read_text().splitlines()
    assert len(bank) == 10 * rounds
    profile = json.loads((out / "calibrated.json").read_text())
    assert profile["profile"] == "calibrated" and "Table S2 (all nine cells)" in profile["saw"]
    assert profile["fit"] == json.loads((assets_dir() / "profiles" / "prior.json").read_text())["fit"]  # the prior's
    assert profile["bank"]["rounds"] == rounds
    posterior = (out / "posterior_samples.csv").read_text().splitlines()  # what --install ships
    assert posterior[0].split(",") == list(params) and len(posterior) > 1
    assert profile["bank"]["calibrated"] == list(params) and profile["bank"]["log_prior"] == list(log)
    assert all(json.loads(line).get("log_prior", []) == list(log) for line in bank)  # every round's rows
    lines = (out / "loro_table_s2.csv").read_text().splitlines()
    assert lines[0].startswith("t_update_s,kp,success_rate_pct") and len(lines) == 10
    summary = json.loads((out / "summary.json").read_text())
    (out / "bank.jsonl").write_text("\n".join(bank[:cut_after]) + "\n")  # as if interrupted there
    if resume_with_cli:
        assert main([*args, "--out", str(out)]) == 0
    else:
        with Executor(1) as ex:
            stored = cb.run_bank(out, 10, 0, 1, ex, params=params, log=log)  # the rows of every round kept
            rows = [row for row in stored if cb.bank_round(row) == 1]
            assert len(rows) == 10 and len(stored) == max(cut_after, 10)
            for r in range(2, rounds + 1):
                before = [row for row in stored if cb.bank_round(row) == r]
                drawn, _ = cb.run_round(out, r, rows + before, cb.load_targets(data), 10, 0, 1, ex, max_epochs=3)
                assert len(drawn) == 10
                rows += drawn
    assert (out / "bank.jsonl").read_text().splitlines() == bank
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cal"]  # nothing (sbi's logs) in the working folder
    return summary


def test_a_small_calibration_runs_end_to_end_and_resumes(tmp_path, tmp_path_factory, monkeypatch, capsys):
    """The whole command on a tiny bank and a second round of posterior draws, its networks'
    training capped, then resumed after the round's eighth draw: the round's eight rows checked
    against its saved draws and the other two simulated again (a prior bank resumed mid-way:
    the adoption test below; the slow test below trains the networks to sbi's stopping rule, on
    the prior bank alone, and resumes it with the command)."""
    # one parameter more, one log-uniform, two networks per posterior, and other declared data:
    # the installed data and Fig. 1F's elytra gain
    data = tmp_path_factory.mktemp("declared") / "data.json"  # outside the working folder, which stays clean
    declared = json.loads((assets_dir() / cb.DATA_FILE).read_text())
    fig1f = {"name": "fig1f/elytra_gain_mm_s", "value": 40.0, "t_update_s": None, "source": "Fig. 1F"}
    data.write_text(json.dumps({**declared, "targets": [*declared["targets"], fig1f]}))
    free = ("--free", "escape_speed_mm_s", "--log-prior", "run_tau_s", "--networks", "2", "--data", str(data))
    params = (*cb.CALIBRATED, "escape_speed_mm_s")
    options = {"resume_with_cli": False, "params": params, "log": ("run_tau_s",), "rounds": 2, "cut_after": 18}
    summary = _small_calibration(tmp_path, monkeypatch, "--max-epochs", "3", *free, **options, data=data)
    assert set(summary["posterior_median"]) == set(params)
    assert summary["data"] == str(data) and "fig1f/elytra_gain_mm_s" in {
        c["name"] for c in summary["posterior_predictive"]
    }
    assert json.loads((tmp_path / "cal" / "calibrated.json").read_text())["bank"]["data"] == str(data)
    assert f"Data: `{data}` (74 targets)" in (tmp_path / "cal" / "report.md").read_text()
    with pytest.raises(SystemExit) as stop:
        main(["calibrate-behaviour", "--data", str(data), "--install", "--out", str(tmp_path / "never")])
    assert stop.value.code == 2 and "--install writes the profile assets/calibration_data.json declares" in (
        capsys.readouterr().err
    )
    reach = summary["reachability"]
    out = tmp_path / "cal"
    report = (out / "report.md").read_text()
    assert f"6 or more of 8 bins in **{reach['table_s1_at_least_6_bins']}** draws" in report
    assert 0 <= reach["table_s1_all_8_bins"] <= reach["table_s1_at_least_6_bins"] <= 10
    # the second round: ten draws of the first posterior inside the prior, saved before simulated
    assert "1 round(s) of sequential NPE, 10 draws each" in report
    assert "log-uniform for `run_tau_s` (`--log-prior`)" in report and summary["log_prior"] == ["run_tau_s"]
    assert "pools the draws of 2 networks" in report and summary["networks"] == 2
    phases = ["prior bank", "round 2", "final posterior and its checks", "held-out posteriors"]
    assert list(summary["phase_wall_s"]) == phases  # each step's own time, not the bank's alone
    assert all(f"{name} " in report for name in phases) and "This run's time" in report
    rows = cb.read_bank(out / "bank.jsonl")
    later = [r for r in rows if cb.bank_round(r) == 2]
    assert [r["index"] for r in later] == [2 * cb.ROUND_INDEX + k for k in range(10)]
    saved = json.loads((out / "round2.json").read_text())
    assert [r["theta"] for r in later] == saved["draws"] and saved["earlier_rows"] == 10
    _, low, high = cb.load_priors(params)
    drawn = np.array([list(d.values()) for d in saved["draws"]])
    assert np.all((drawn >= low) & (drawn < high))
    targets, prior = cb.load_targets(), [r for r in rows if cb.bank_round(r) == 1]
    with pytest.raises(ValueError, match=r"round2\.json holds 10 draws .* not --round-draws 12"):
        cb.run_round(out, 2, rows, targets, 12, 0, 1, None, max_epochs=3)
    with pytest.raises(ValueError, match="round 2's bank rows need the posterior they were drawn from"):
        cb.fit_posterior(prior + later, targets, 0, max_epochs=3)
    # two networks' draws are each network's own share, pooled; one network is the posterior alone
    pooled, _ = cb.fit_posterior(prior, targets, 5, samples=7, max_epochs=3, networks=2)
    alone = []
    for k, share in ((0, 4), (1, 3)):
        posterior, observed, lo, hi = cb.train_posterior(prior, targets, 5 + k, 3)
        alone.append(cb.sample_in_prior(posterior, observed, lo, hi, share)[0])
    assert np.array_equal(pooled, np.concatenate(alone))
    first, _ = cb.fit_posterior(prior, targets, 5, samples=4, max_epochs=3)
    assert np.array_equal(first, alone[0])


@pytest.mark.slow
def test_a_small_calibration_trains_its_networks_to_convergence_and_resumes(tmp_path, monkeypatch):
    summary = _small_calibration(tmp_path, monkeypatch)
    assert set(summary["posterior_median"]) == set(cb.CALIBRATED)


def test_the_paper_predicts_itself_and_a_far_prediction_scores_nothing():
    from beetle_sim.experiments.analysis import load_paper_table_s2

    paper = load_paper_table_s2()
    assert cb.loro_scores(paper) == {
        "success_in_wilson_95": 9,
        "navigation_time_within_30pct": 9,
        "linear_speed_within_30pct": 9,
        "cells": 9,
    }
    far = [
        {
            **r,
            "success_rate_pct": 0.0,
            "navigation_time_s": 3 * r["navigation_time_s"],
            "linear_speed_mm_s": 0.5 * r["linear_speed_mm_s"],
        }
        for r in paper
    ]
    assert set(cb.loro_scores(far).values()) == {0, 9}


def test_reachability_counts_the_draws_that_reach_the_data_combination():
    targets = [
        {"name": "s2/1/0.5/success", "value": 70.0, "source": "test"},
        {"name": "s1/left/33-40/mean", "value": -27.0, "source": "test"},
        {"name": "s1/right/33-40/mean", "value": 29.0, "source": "test"},
    ]

    def row(success, left, right, unilateral):
        stats = {"s2/1/0.5/success": success, "s1/left/33-40/mean": left, "s1/right/33-40/mean": right}
        return {"stats": {**stats, "exclusions/unilateral": unilateral}}

    bank = [
        row(95.0, -30.0, 30.0, 20),
        row(70.0, -10.0, 12.0, 30),
        row(72.0, -26.0, 27.0, 80),
        row(60.0, None, 5.0, 50),
    ]
    r = cb.reachability(bank, targets)
    assert r["draws"] == 4 and r["paper_success_pct"] == 70.0 and r["paper_top_bin_deg"] == 28.0
    assert r["unilateral_in_band"] == 2 and r["and_success_at_most_ci_high"] == 1
    assert r["draws_with_paper_top_bin_and_success"] == 1  # the third: 26.5° >= 0.9 x 28°, success 72 %
    assert r["success_top_bin_correlation"] > 0.5
    assert r["table_s1_at_least_6_bins"] == r["table_s1_all_8_bins"] == r["table_s1_most_bins"] == 0


def test_reachability_counts_the_draws_that_meet_table_s1_as_every_sweep_report_does():
    """A draw with the paper's eight cells matches all 8; moving one mean by 3° (over the ±2.5°)
    and another SD by 40 % (over ±35 %) leaves 6; a missing bin does not match."""
    from beetle_sim.reference import load_table_s1

    def stats(shift=None, widen=None, drop=None):
        out = {"exclusions/unilateral": 30}
        for p in load_table_s1():
            key = f"s1/{p['side']}/{p['freq_low_hz']}-{p['freq_high_hz']}"
            mean = p["mean_deg"] + (3.0 if key == shift else 0.0)
            sd = p["sd_deg"] * (1.4 if key == widen else 1.0)
            out[f"{key}/mean"], out[f"{key}/sd"] = (None, None) if key == drop else (mean, sd)
        return {"stats": out}

    bank = [
        stats(),
        stats(shift="s1/left/10-16", widen="s1/right/33-40"),
        stats(drop="s1/left/17-24"),
    ]
    r = cb.reachability(bank, [{"name": "s1/left/33-40/mean", "value": -27.0, "source": "test"}])
    assert (r["table_s1_at_least_6_bins"], r["table_s1_all_8_bins"], r["table_s1_most_bins"]) == (3, 1, 8)


def test_a_bank_is_adopted_only_where_its_draws_replay_exactly(tmp_path, monkeypatch):
    """Rows simulated under other source (another digest) are taken once three of them, simulated
    again here, give the same statistics; a row the bank got wrong, or another seed's draws, are
    refused, and nothing is written. Every line taken or simulated is fsynced as it is written."""
    import os

    from beetle_sim.executor import Executor

    synced = []
    monkeypatch.setattr(os, "fsync", lambda fd: synced.append(os.fstat(fd).st_size))

    source, out = tmp_path / "old", tmp_path / "new"
    source.mkdir()
    out.mkdir()
    with Executor(1) as ex:
        first = cb.run_bank(source, 2, 0, 1, ex)
        rows = cb.run_bank(source, 4, 0, 1, ex)  # the bank resumed: draws 2 and 3 simulated, 0 and 1 kept
        assert [r["index"] for r in first] == [0, 1] and [r["index"] for r in rows] == [0, 1, 2, 3]
        assert len(synced) == 4 and synced == sorted(set(synced))  # one line each, growing the file
        old = [{**r, "config_digest": "another-source"} for r in rows]  # as a bank of another commit reads
        for r in old:  # and of a commit before Fig. 1F's statistic: a statistic added is no other simulator
            del r["stats"]["fig1f/elytra_gain_mm_s"]
        (source / "bank.jsonl").write_text("".join(jsonio.dumps(r) + "\n" for r in old))
        with pytest.raises(ValueError, match="draw 0 was simulated under another configuration"):
            cb.run_bank(source, 4, 0, 1, ex)
        with pytest.raises(ValueError, match=r"draw 0 is not prior draw 0 of --seed 1"):
            cb.adopt_bank(source, out, 4, 1, 1, ex, cb.CALIBRATED)
        wrong = [{**old[0], "stats": {**old[0]["stats"], "s2/1/0.5/success": -1.0}}, *old[1:]]
        (source / "bank.jsonl").write_text("".join(jsonio.dumps(r) + "\n" for r in wrong))
        with pytest.raises(ValueError, match=r"draw 0 simulated here gives s2/1/0.5/success = .*, the bank -1.0"):
            cb.adopt_bank(source, out, 4, 0, 1, ex, cb.CALIBRATED)
        assert not (out / "bank.jsonl").exists()
        (source / "bank.jsonl").write_text("".join(jsonio.dumps(r) + "\n" for r in old))
        adopted = cb.adopt_bank(source, out, 4, 0, 1, ex, cb.CALIBRATED)
        assert adopted["rows"] == 4 and adopted["replayed"] == [0, 2, 3]
        assert len(synced) == 8 and synced[-1] == (out / "bank.jsonl").stat().st_size
        assert cb.adopt_bank(source, out, 4, 0, 1, ex, cb.CALIBRATED)["rows"] == 0  # taken once
    bank = cb.run_bank(out, 4, 0, 1, ex=None)  # resumes under this simulator: nothing to simulate
    assert [r["stats"] for r in bank] == [r["stats"] for r in cb.read_bank(source / "bank.jsonl")]
    assert {r["adopted_from"] for r in bank} == {"another-source"}
    with pytest.raises(ValueError, match="bank draw 0 holds no statistic 'fig1f/elytra_gain_mm_s'"):
        cb.bank_matrices(bank, ["s2/1/0.5/success", "fig1f/elytra_gain_mm_s"])
