"""The responses measured inside the navigations (experiments/responses.py) on records whose
answers are known."""

import numpy as np
import pytest

from beetle_sim.envs import Path
from beetle_sim.experiments import responses
from beetle_sim.experiments.protocol import trial_metrics
from beetle_sim.reference import load_table_s1


def _record(trial=0, kp=0.5, success=True, excluded=False, sides=(), freqs=(), angles=(), **extra):
    return {
        "beetle": 0,
        "trial": trial,
        "kp": kp,
        "t_update": 1.0,
        "success": success,
        "excluded": excluded,
        "exclusion": "",
        "outcome": "reached" if success else "timeout",
        "navigation_time_s": 10.0,
        "control_effort": 10,
        "turn_sides": list(sides),
        "frequencies_hz": list(freqs),
        "turning_angles_deg": list(angles),
        **extra,
    }


def _paper_like_records(shift_deg=0.0):
    """Angles whose per-bin mean and SD are exactly the paper's (one bin shifted by ``shift_deg``)."""
    rng = np.random.default_rng(0)
    sides, freqs, angles = [], [], []
    for k, row in enumerate(load_table_s1()):
        z = rng.standard_normal(200).clip(-2.0, 2.0)
        z = (z - z.mean()) / z.std(ddof=1)
        values = row["mean_deg"] + row["sd_deg"] * z + (shift_deg if k == 0 else 0.0)
        sides += [row["side"]] * 200
        freqs += [row["freq_low_hz"]] * 200
        angles += values.tolist()
    return [_record(sides=sides, freqs=freqs, angles=angles)]


def test_paper_table_s1_matches_itself_and_a_shifted_bin_does_not():
    rows = responses.navigation_table_s1(_paper_like_records())
    assert responses.table_s1_match(rows) == {"bins_matched": 8, "bins": 8, "graded": True}
    shifted = responses.navigation_table_s1(_paper_like_records(shift_deg=3.0))
    assert responses.table_s1_match(shifted)["bins_matched"] == 7


def test_only_the_analysed_navigations_of_kp_half_count():
    base = _paper_like_records()[0]
    other = {**base, "kp": 0.25, "turning_angles_deg": [90.0] * len(base["turning_angles_deg"])}
    excluded = {**other, "kp": 0.5, "excluded": True}
    rows = responses.navigation_table_s1([base, other, excluded])
    assert responses.table_s1_match(rows)["bins_matched"] == 8
    assert sum(r["n"] for r in rows) == len(base["turning_angles_deg"])


def test_the_report_gives_table_s1_over_the_successful_navigations_beside_the_analysed_ones():
    """A failed analysed navigation whose turns are all zero drags the analysed table off the
    paper's; the successful-only table is the paper's again, and the report says both."""
    won = _paper_like_records()[0]
    lost = {**won, "success": False, "outcome": "left_floor", "turning_angles_deg": [0.0] * len(won["frequencies_hz"])}
    s = responses.summary([won, lost])
    assert s["table_s1_match"]["bins_matched"] == 0 and s["table_s1_match_successful"]["bins_matched"] == 8
    assert sum(r["n"] for r in s["table_s1_kp_0.5_successful"]) == len(won["turning_angles_deg"])
    text = responses.summary_md(s)
    assert "**0/8** bins" in text and "Over the successful navigations alone: **8/8** bins" in text
    n_all = sum(r["n"] for r in s["table_s1_kp_0.5"])  # after the trimming; the zeros are in it
    assert n_all > len(won["turning_angles_deg"])
    assert f"{len(won['turning_angles_deg'])} turns measured against {n_all} over all analysed ones" in text


def test_session_attenuation_compares_the_first_and_last_four_trials():
    early = [
        _record(trial=k, success=True, sides=["left"] * 3, freqs=[12] * 3, angles=[-20.0, -21.0, -22.0])
        for k in range(4)
    ]
    late = [
        _record(trial=8 + k, success=k < 2, sides=["left"] * 3, freqs=[12] * 3, angles=[-10.0, -11.0, -12.0])
        for k in range(4)
    ]
    a = responses.session_attenuation(early + late)
    assert a["failure_early_pct"] == 0 and a["failure_late_pct"] == 50 and a["failure_rise_points"] == 50
    assert a["turning_by_bin"][0]["early_deg"] == pytest.approx(21.0)
    assert a["turning_by_bin"][0]["late_deg"] == pytest.approx(11.0)
    assert a["bins_smaller_late"] == 1 and a["pooled_welch_p"] < 1e-6


def test_stimuli_per_decision_counts_decisions_from_the_navigation_time():
    r = _record(control_effort=8, freqs=[20] * 5, sides=["left"] * 5)  # 10 s at t_update 1.0: 10 decisions
    d = responses.stimuli_per_decision([r])[1.0]
    assert d == {"all": 0.8, "antenna": 0.5, "n": 1}


def test_the_elytra_gain_is_the_speed_after_onset_minus_before():
    t = np.arange(0.0, 4.0, 0.01)
    speed = np.where(t < 2.0, 10.0, 30.0)  # mm/s, jumping at the elytra onset
    x = np.concatenate([[0.0], np.cumsum(speed[1:] * 0.01)])
    trajectory = np.stack([t, x, np.zeros_like(t), np.zeros_like(t)], axis=1)
    elytra = {"kind": "elytra", "side": "", "frequency_hz": 20.0}
    info = {
        "trajectory": trajectory,
        # the first onset has no 0.5 s before it, the last none after: only the middle one is measured
        "stimuli": [
            {**elytra, "time_s": 0.2, "answer": "frozen"},
            {**elytra, "time_s": 2.0, "answer": "answered"},
            {**elytra, "time_s": 3.8, "answer": "missed"},
        ],
        "lost_frame_fraction": 0.0,
        "success": True,
        "outcome": "reached",
        "navigation_time_s": 4.0,
    }
    m = trial_metrics(info, Path([[-100.0, 0.0], [100.0, 0.0]]))
    # the 100 ms speed window blurs the jump into both windows by ~1 mm/s
    assert m["elytra_gains_mm_s"] == [pytest.approx(20.0, abs=1.5)]
    assert m["elytra_answers"] == ["answered"] and m["elytra_stimuli"] == 3  # each gain's own answer


def test_the_elytra_gain_is_split_by_what_the_beetle_did_with_the_stimulus():
    kept = _record(
        elytra_gains_mm_s=[40.0, 30.0, 0.0, -2.0], elytra_answers=["answered", "answered", "frozen", "missed"]
    )
    other_kp = _record(kp=0.25, elytra_gains_mm_s=[90.0], elytra_answers=["answered"])
    excluded = _record(excluded=True, elytra_gains_mm_s=[90.0], elytra_answers=["answered"])
    old = _record(elytra_gains_mm_s=[90.0])  # recorded before answers: skipped
    rows = {r["answer"]: r for r in responses.elytra_by_answer([kept, other_kp, excluded, old])}
    assert set(rows) == {"answered", "woke", "missed", "frozen", "escaping", "feigned"}  # not "stopped", "backed"
    assert rows["answered"] == {"answer": "answered", "n": 2, "share_pct": 50.0, "mean_mm_s": 35.0}
    assert rows["frozen"]["n"] == 1 and rows["frozen"]["mean_mm_s"] == 0.0 and rows["missed"]["share_pct"] == 25.0
    assert rows["woke"]["n"] == 0 and np.isnan(rows["woke"]["mean_mm_s"])
    assert responses.elytra_by_answer([old]) == []
    section = responses.summary_md(responses.summary([kept]))
    assert (
        "each of the 4 stimuli" in section
        and "answered 50.0 % (35.0 mm/s); missed 25.0 % (-2.0 mm/s); frozen 25.0 % (0.0 mm/s)" in section
    )


def test_fig_s5c_numbers_each_beetles_elytra_stimuli_across_its_session_in_groups_of_twenty():
    """Beetle 0: 30 stimuli over trials 0 and 1 (given out of order), a trial between them
    excluded; beetle 1: 25 in one trial. Stimuli 1-20 of both fall in the first group."""
    b0_late = _record(trial=1, elytra_gains_mm_s=[10.0] * 10, elytra_answers=["frozen"] * 10)
    b0_early = _record(trial=0, elytra_gains_mm_s=[40.0] * 20, elytra_answers=["answered"] * 20)
    b0_skipped = _record(trial=2, excluded=True, elytra_gains_mm_s=[99.0] * 5, elytra_answers=["answered"] * 5)
    b1 = {**_record(trial=0, elytra_gains_mm_s=[30.0] * 20 + [20.0] * 5), "beetle": 1}  # no answers recorded
    c = responses.elytra_attenuation([b0_late, b1, b0_skipped, b0_early])
    first, second = c["groups"]
    assert c["stimuli"] == 55 and (first["first"], first["last"], second["first"]) == (1, 20, 21)
    assert first["n"] == 40 and first["mean_mm_s"] == pytest.approx(35.0)
    assert second["n"] == 15 and second["mean_mm_s"] == pytest.approx((10 * 10.0 + 5 * 20.0) / 15)
    assert first["answering_pct"] == 100.0 and first["answering_mean_mm_s"] == 40.0  # beetle 1 has no answers
    assert second["answering_pct"] == 0.0 and np.isnan(second["answering_mean_mm_s"])
    assert c["spearman_rho"] < 0 and c["spearman_p"] < 1e-6
    assert responses.s5c_shown(c) == []  # neither group has the paper's 52 points
    empty = responses.elytra_attenuation([b0_skipped])
    assert empty["groups"] == [] and empty["stimuli"] == 0 and np.isnan(empty["spearman_rho"])
    assert "S5C" not in responses.summary_md(responses.summary([b0_late, b0_early]))  # no group of 52
    three = [
        {**b0_early, "beetle": b, "elytra_gains_mm_s": [39.0, 41.0] * 10} for b in range(3)
    ]  # 60 stimuli in the first group: reported
    assert "| 40.0 (n 60); Spearman" in responses.summary_md(responses.summary(three))


@pytest.mark.parametrize("clock", ["after_train", "fixed"])
def test_the_decision_clock_sets_the_stimuli_per_decision(clock):
    from beetle_sim.experiments.calibrate_behaviour import simulate
    from beetle_sim.experiments.protocol import SweepConfig

    records = simulate(SweepConfig(beetles=2, backend="reduced", decision_clock=clock))
    wins = [r for r in records if r["success"] and not r["excluded"]]
    assert len(wins) >= 6
    per = responses.stimuli_per_decision(wins)
    for t_update, d in per.items():
        if not d["n"]:
            continue
        if clock == "fixed":  # every P-controller decision stimulates, one per t_update
            assert d["all"] == pytest.approx(1.0, abs=0.03)
        else:  # each waits out its train: 0.4 s antenna, 0.2 s elytra
            assert t_update / (t_update + 0.4) - 0.03 <= d["all"] <= t_update / (t_update + 0.2) + 0.03


def test_turns_are_split_by_run_position_and_outcome_in_the_stimulated_direction():
    # left antenna: the stimulated turn is negative; 12 Hz and 36 Hz fall in the first and last bins
    won = _record(
        sides=["left", "left", "left", "right"],
        freqs=[36, 36, 36, 12],
        angles=[-30.0, -20.0, -2.0, 10.0],
        turn_run_positions=[1, 2, 3, 1],
    )
    lost = _record(success=False, sides=["left"], freqs=[36], angles=[4.0], turn_run_positions=[5])
    old = _record(sides=["left"], freqs=[36], angles=[-90.0])  # recorded before run positions: skipped
    rows = responses.turning_by_run_position([won, lost, old])
    top = {g["group"]: g for g in rows[3]["groups"]}
    assert top["first of a run"]["mean_deg"] == 30.0 and top["second"]["mean_deg"] == 20.0
    assert top["third or later"]["n"] == 2 and top["third or later"]["mean_deg"] == pytest.approx(-1.0)
    assert top["third or later"]["small_pct"] == 100.0
    assert top["trial reached"]["n"] == 3 and top["trial failed"]["mean_deg"] == -4.0
    assert {g["group"]: g["mean_deg"] for g in rows[0]["groups"]}["first of a run"] == 10.0
    assert responses.turning_by_run_position([old]) == []


def test_turns_by_run_position_take_other_kps_and_excluded_trials_when_asked():
    """The report's measure is over the analysed Kp 0.5 navigations; ``kp=None`` takes every Kp and
    ``analysed_only=False`` the excluded trials too (``tools/run_positions.py`` asks for both)."""
    kept = _record(sides=["left"], freqs=[36], angles=[-30.0], turn_run_positions=[1])
    other_kp = _record(kp=0.25, sides=["left"], freqs=[36], angles=[-10.0], turn_run_positions=[1])
    excluded = _record(excluded=True, sides=["left"], freqs=[36], angles=[-2.0], turn_run_positions=[16])

    def top(**kwargs):
        rows = responses.turning_by_run_position([kept, other_kp, excluded], **kwargs)
        return {g["group"]: (g["n"], g["mean_deg"]) for g in rows[3]["groups"]}

    assert top()["first of a run"] == (1, 30.0) and top()["third or later"][0] == 0
    assert top(kp=None)["first of a run"] == (2, 20.0) and top(kp=None)["third or later"][0] == 0
    assert top(analysed_only=False)["third or later"] == (1, 2.0)
    assert top(kp=None, analysed_only=False)["first of a run"] == (2, 20.0)


def test_turns_are_split_by_what_the_beetle_did_with_the_stimulus():
    won = _record(
        sides=["left", "left", "left", "right"],
        freqs=[36, 36, 36, 12],
        angles=[-30.0, -26.0, 1.0, 10.0],
        turn_answers=["answered", "woke", "escaping", "missed"],
    )
    other_kp = _record(kp=0.25, sides=["left"], freqs=[36], angles=[-10.0], turn_answers=["answered"])
    old = _record(sides=["left"], freqs=[36], angles=[-90.0])  # recorded before answers: skipped
    rows = responses.turning_by_answer([won, other_kp, old])
    top, low = rows[3], rows[0]
    assert top["n"] == 3 and top["answers"] == {
        "answered": 1,
        "woke": 1,
        "missed": 0,
        "stopped": 0,
        "frozen": 0,
        "escaping": 1,
        "backed": 0,
    }
    assert top["all"]["mean_deg"] == pytest.approx((30.0 + 26.0 - 1.0) / 3) and top["all"]["n"] == 3
    assert top["answering"]["mean_deg"] == pytest.approx(28.0) and top["answering"]["n"] == 2
    assert low["answers"]["missed"] == 1 and low["answering"]["n"] == 0
    assert responses.turning_by_answer([old]) == []
    section = responses.summary_md(responses.summary([won]))
    assert "| 33-40 | 3 | 33 % | 33 % | 0 % | 0 % | 0 % | 33 % | 0 % | 18.3 ± " in section


def test_the_records_say_what_each_beetle_did_with_each_stimulus():
    """A simulated sweep's records label every measured antenna and elytra stimulus with the
    response model's answer; a stimulus answered (or woken to) is one that got a turn, and the share of
    each answer follows the profile's rates (deaf beetles: none of them answer)."""
    from beetle_sim.experiments.calibrate_behaviour import simulate
    from beetle_sim.experiments.protocol import SweepConfig
    from beetle_sim.response import ANSWERS

    def answers(**overrides):
        config = SweepConfig(beetles=1, trials=6, backend="reduced", response_overrides=overrides)
        records = simulate(config)
        assert all(len(r["turn_answers"]) == len(r["turning_angles_deg"]) for r in records)
        assert all(len(r["elytra_answers"]) == len(r["elytra_gains_mm_s"]) for r in records)
        return [a for r in records for a in r["turn_answers"]]

    default = answers()
    assert set(default) <= set(ANSWERS) and default.count("answered") > len(default) / 2
    awake = {"freeze_rate_per_s": 0.0, "escape_rate_per_s": 0.0}  # no beetle deaf to a stimulus
    assert set(answers(**awake, antenna_miss_probability=1.0, antenna_stop_probability=0.0)) == {"missed"}
    assert set(answers(**awake, antenna_miss_probability=0.0, antenna_stop_probability=1.0)) == {"stopped"}
    assert set(answers(**awake, antenna_miss_probability=0.0, antenna_stop_probability=0.0)) == {"answered"}
    deaf_elytra = SweepConfig(
        beetles=1, trials=6, backend="reduced", response_overrides={**awake, "elytra_miss_probability": 1.0}
    )
    assert {a for r in simulate(deaf_elytra) for a in r["elytra_answers"]} == {"missed"}


def test_the_runs_that_excluded_trials_say_what_the_beetle_did_deep_in_them():
    run = list(range(1, 17))  # one run of 16 on the left antenna: its 5th to 16th stimuli count
    answers = ["answered"] * 4 + ["frozen"] * 9 + ["answered"] * 3
    excluded = _record(
        excluded=True,
        exclusion="unilateral",
        sides=["left"] * 16,
        freqs=[40] * 16,
        angles=[-20.0] * 4 + [0.0] * 9 + [-4.0] * 3,
        turn_run_positions=run,
        turn_answers=answers,
    )
    analysed = _record(sides=["left"] * 6, freqs=[40] * 6, angles=[-20.0] * 6)
    u = responses.unilateral_answers([excluded, analysed])
    assert u["trials"] == 1 and u["stimuli"] == 12
    assert u["answers_pct"]["frozen"] == pytest.approx(75.0) and u["answers_pct"]["answered"] == pytest.approx(25.0)
    assert u["mean_turn_deg"] == pytest.approx(1.0)
    assert responses.unilateral_answers([analysed])["stimuli"] == 0
