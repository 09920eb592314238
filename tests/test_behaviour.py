"""Stop-and-go runs, immobility bouts and failing responses (issue 12), and the profiles."""

import json
from dataclasses import fields, replace

import numpy as np
import pytest

from beetle_sim import AntennaStimulus, ElytraStimulus
from beetle_sim.envs.mocap import MocapParams
from beetle_sim.model_files import assets_dir
from beetle_sim.profiles import DEFAULT_PROFILE, PROFILES, load_profile, model_params, split_overrides
from beetle_sim.response import (
    ANSWERED,
    BACKED,
    ESCAPING,
    FEIGNED,
    FROZEN,
    MISSED,
    STOPPED,
    WOKE,
    ResponseModel,
    ResponseParams,
    SessionState,
    draw_traits,
    load_response_params,
    train_response_integral,
)

DT = 0.002


@pytest.fixture(scope="module")
def params():
    quiet = {"wander_yaw_sd_deg_s": 0.0, "pause_rate_per_s": 0.0, "speed_fluctuation": 0.0}
    return load_response_params(profile="s1", **quiet)  # the mechanisms, on the fit alone


def _model(params, seed=0, rows=1):
    model = ResponseModel(params, SessionState(rows), DT)
    for k in range(rows):
        model.set_traits(k, draw_traits(params, k))
        model.start_trial(k, np.random.default_rng([seed, k]))
    return model


def test_a_stimulus_starts_a_run_that_decays_to_the_resting_activity(params):
    p = replace(params, rest_activity=0.2, run_tau_s=2.0)
    model = _model(p)
    free = model.free_speed[0]
    _, speed = model.advance([0], [5000])  # 10 s after being placed: resting
    assert speed[0, -1] == pytest.approx(free * (0.2 + 0.8 * np.exp(-10.0 / 2.0)), rel=1e-6)
    model.deliver([0], [ElytraStimulus()])
    _, speed = model.advance([0], [3000])
    assert speed[0, 2999] == pytest.approx(free * (0.2 + 0.8 * np.exp(-6.0 / 2.0)), rel=1e-3)
    assert speed[0, :500].max() > 0.9 * free  # the run, and the elytra thrust on top


def test_misses_and_stops_happen_at_their_rates(params):
    p = replace(params, antenna_miss_probability=0.2, antenna_stop_probability=0.1, habituation_per_stimulus=0.0)
    model = _model(p, rows=400)
    rows = np.arange(400)
    missed = stopped = 0
    for _ in range(5):
        yaw, _ = model.deliver(rows, [AntennaStimulus("left", 25.0)] * 400)
        # each stimulus labelled with what the beetle did (the labels the records carry)
        stopping = model._paused.copy()
        assert np.array_equal(model.last_answer == ANSWERED, yaw != 0.0)
        assert np.array_equal(model.last_answer == MISSED, (yaw == 0.0) & ~stopping)
        assert np.array_equal(model.last_answer == STOPPED, (yaw == 0.0) & stopping)
        model.advance(rows, np.full(400, 10))
        paused = model._paused.copy()
        missed += int(np.sum((yaw == 0.0) & ~paused))
        stopped += int(np.sum((yaw == 0.0) & paused))
        model.advance(rows, np.full(400, 5000))  # let every stop end
        model._paused[:] = False
    n = 2000
    # Binomial 4-SD bands around 20 % and 10 %.
    assert abs(missed / n - 0.2) < 4 * np.sqrt(0.2 * 0.8 / n)
    assert abs(stopped / n - 0.1) < 4 * np.sqrt(0.1 * 0.9 / n)


def test_a_frozen_beetle_stands_still_and_stimuli_only_sometimes_wake_it(params):
    p = replace(params, freeze_rate_per_s=0.5, freeze_median_s=30.0, freeze_log_sd=0.1, freeze_wake_probability=0.0)
    model = _model(p, rows=50)
    rows = np.arange(50)
    yaw, speed = model.advance(rows, np.full(50, 10_000))  # 20 s: most beetles freeze within it
    frozen_now = model._frozen.copy()
    assert 0.9 < frozen_now.mean() <= 1.0
    assert np.all(speed[frozen_now, -1] == 0.0)
    answered_yaw, _ = model.deliver(rows, [AntennaStimulus("right", 30.0)] * 50)
    assert np.all(answered_yaw[frozen_now] == 0.0) and np.all(answered_yaw[~frozen_now] > 0.0)
    assert np.array_equal(model.last_answer, np.where(frozen_now, FROZEN, ANSWERED))
    woken = _model(replace(p, freeze_wake_probability=1.0), rows=50)
    woken.advance(rows, np.full(50, 10_000))
    was = woken._frozen.copy()
    yaw, _ = woken.deliver(rows, [AntennaStimulus("right", 30.0)] * 50)
    assert np.all(yaw[was] > 0.0) and not woken._frozen.any()
    assert was.any() and np.array_equal(woken.last_answer, np.where(was, WOKE, ANSWERED))


def test_a_deep_freeze_outlasts_every_stimulus_and_ends_on_its_own(params):
    p = replace(params, freeze_rate_per_s=1.0, freeze_median_s=30.0, freeze_log_sd=0.1, freeze_wake_probability=1.0)
    model = _model(replace(p, freeze_deep_fraction=0.5), rows=400)
    rows = np.arange(400)
    model.advance(rows, np.full(400, 5000))  # 10 s: nearly every beetle freezes within it
    was, deep = model._frozen.copy(), model._frozen & model._deep
    model.freeze_rate[:] = 0.0  # no new freezes from here on
    yaws = []
    for _ in range(10):  # ten stimuli, each of which wakes a shallow freeze
        yaws.append(model.deliver(rows, [AntennaStimulus("right", 30.0)] * 400)[0])
        model.advance(rows, np.full(400, 500))
    yaws = np.array(yaws)
    assert np.all(yaws[:, deep] == 0.0) and np.all(yaws[:, ~deep] > 0.0)
    n = int(was.sum())  # half the freezes are deep (a 4-SD binomial band)
    assert n > 300 and abs(deep.sum() / n - 0.5) < 4 * np.sqrt(0.25 / n)
    model.advance(rows, np.full(400, 22_500))  # 45 s on: the ~30 s bouts have ended
    assert not model._frozen.any()
    assert np.all(model.deliver(rows, [AntennaStimulus("right", 30.0)] * 400)[0] > 0.0)


def test_an_elytra_stimulus_can_set_off_death_feigning_that_no_stimulus_ends(params):
    p = replace(params, elytra_miss_probability=0.0, freeze_wake_probability=1.0, freeze_log_sd=0.1)
    model = _model(replace(p, elytra_feign_probability=0.3, feign_median_s=20.0), rows=400)
    rows = np.arange(400)
    _, thrust = model.deliver(rows, [ElytraStimulus()] * 400)
    feigning = model._frozen.copy()
    n = 400  # a 4-SD binomial band around 30 %, and no thrust from a feigning beetle
    assert abs(feigning.mean() - 0.3) < 4 * np.sqrt(0.3 * 0.7 / n)
    assert np.all(thrust[feigning] == 0.0) and np.all(thrust[~feigning] > 0.0)
    assert np.array_equal(model.last_answer, np.where(feigning, FEIGNED, ANSWERED))
    _, speed = model.advance(rows, np.full(400, 500))
    assert np.all(speed[feigning] == 0.0) and np.all(speed[~feigning, -1] > 0.0)
    model.params = replace(model.params, elytra_feign_probability=0.0)  # no new bouts from here on
    for _ in range(5):  # stimuli on either channel, each of which would wake a shallow freeze
        yaw, _ = model.deliver(rows, [AntennaStimulus("right", 30.0)] * 400)
        assert np.all(yaw[feigning] == 0.0) and np.all(yaw[~feigning] > 0.0)
        model.advance(rows, np.full(400, 500))
    model.advance(rows, np.full(400, 15_000))  # 36 s in all: the ~20 s bouts have ended
    assert not model._frozen.any()
    assert np.all(model.deliver(rows, [AntennaStimulus("right", 30.0)] * 400)[0] > 0.0)
    antenna = _model(replace(p, elytra_feign_probability=1.0), rows=50)
    antenna.deliver(np.arange(50), [AntennaStimulus("left", 20.0)] * 50)
    assert not antenna._frozen.any()  # antenna stimuli steer; only the elytra set it off


def test_each_beetle_keeps_its_own_turning_bias_while_it_moves_and_not_when_it_stands(params):
    p = replace(params, turn_bias_sd_deg_s=6.0, rest_activity=0.5, run_tau_s=1.0)
    biases = np.array([draw_traits(p, b).turn_bias_deg_s for b in range(2000)])
    assert abs(biases.mean()) < 4 * 6.0 / np.sqrt(2000) and abs(biases.std() / 6.0 - 1) < 0.1
    assert draw_traits(p, 7) == draw_traits(p, 7) and draw_traits(p, 7) != draw_traits(p, 8)
    # the traits drawn before it are those of a population without it
    assert replace(draw_traits(p, 7), turn_bias_deg_s=0.0) == draw_traits(params, 7)
    model = _model(p, rows=3)
    rows = np.arange(3)
    yaw, speed = model.advance(rows, np.full(3, 5000))  # no wander: the yaw is the bias x activity
    activity = speed / model.free_speed[:, None]
    np.testing.assert_allclose(yaw, model.turn_bias[:, None] * activity, rtol=1e-12, atol=1e-12)
    assert np.all(np.abs(yaw[:, -1]) > 0.45 * np.abs(model.turn_bias))  # still turning at rest activity
    model._frozen[:] = True
    model._freeze_switch_s[:] = np.inf
    yaw, _ = model.advance(rows, np.full(3, 500))
    assert np.all(yaw == 0.0)  # a beetle that stands does not turn
    assert not _model(params, rows=3).turn_bias.any()


def test_freezes_grow_more_likely_as_the_session_attenuates(params):
    p = replace(params, freeze_rate_per_s=0.01, failure_fatigue=5.0)
    model = _model(p)
    assert model.fatigue(0) == pytest.approx(1.0)
    model.session.level[0] = 0.4
    assert model.fatigue(0) == pytest.approx(1.0 + 5.0 * 0.6)


def test_the_new_mechanisms_keep_the_output_independent_of_chunking(params):
    p = load_profile("prior").overrides
    fast = {"pause_rate_per_s": 1.0, "pause_mean_s": 0.3, "freeze_rate_per_s": 0.2, "freeze_median_s": 0.5}
    busy = replace(params, **{**p, **fast})
    a, b = _model(busy, seed=3), _model(busy, seed=3)
    yaw_a, speed_a = a.advance([0], [2000])
    parts = [b.advance([0], [n]) for n in (1, 700, 999, 300)]
    assert np.any(speed_a == 0.0)
    assert np.array_equal(yaw_a[0], np.concatenate([q[0][0] for q in parts]))
    assert np.array_equal(speed_a[0], np.concatenate([q[1][0] for q in parts]))


def test_s1_is_the_fit_alone_and_the_prior_sets_only_sourced_values_in_their_brackets():
    fitted = json.loads((assets_dir() / "response_fit.json").read_text())["fitted"]
    assert load_response_params(profile="s1") == ResponseParams().with_fit(fitted)
    assert model_params("s1")[1] == MocapParams()
    # a beetle built without a profile is the calibrated one (issue 12: ``calibrated`` is the default)
    assert DEFAULT_PROFILE == "calibrated" and model_params() == model_params("calibrated")
    assert load_response_params() == load_response_params(profile="calibrated") != load_response_params(profile="s1")
    data = json.loads((assets_dir() / "profiles" / "prior.json").read_text())
    names = {f.name for f in fields(ResponseParams)} | {f.name for f in fields(MocapParams)}
    for name, entry in data["params"].items():
        low, high = entry["bracket"]
        assert name in names and low <= entry["value"] <= high and entry["source"]
    prior, capture = model_params("prior")
    assert all(getattr(prior if hasattr(prior, k) else capture, k) == v["value"] for k, v in data["params"].items())
    assert capture.mislabel_fraction == data["params"]["mislabel_fraction"]["value"]
    assert set(PROFILES) == {"s1", "prior", "calibrated"}


def test_a_profile_builds_on_the_fit_its_file_names_and_another_is_refused(tmp_path, monkeypatch):
    """``s1`` (and a profile file naming no fit, as the ninth bank's ``calibrated`` did) starts from
    ``response_fit.json``; ``prior`` names ``response_fit_captured.json``, the fit read through the
    motion capture, and its values go on top of that; a name outside ``FIT_FILES`` is refused."""
    import shutil

    import beetle_sim.profiles as profiles
    from beetle_sim.model_files import FIT_FILES

    fits = {name: json.loads((assets_dir() / name).read_text())["fitted"] for name in FIT_FILES}
    assert fits["response_fit.json"]["elytra_gain_mm_s"] != fits["response_fit_captured.json"]["elytra_gain_mm_s"]
    prior = load_profile("prior")
    assert load_profile("s1").fit == "response_fit.json" and prior.fit == "response_fit_captured.json"
    assert "on `response_fit_captured.json`" in prior.describe()
    built = replace(ResponseParams().with_fit(fits["response_fit_captured.json"]), **prior.overrides)
    assert load_response_params(profile="prior") == built
    calibrated = json.loads((assets_dir() / "profiles" / "calibrated.json").read_text())
    fit = calibrated.get("fit", "response_fit.json")
    assert load_profile("calibrated").fit == fit
    assert load_response_params(profile="calibrated").elytra_gain_mm_s == fits[fit]["elytra_gain_mm_s"]
    copy = tmp_path / "assets"
    shutil.copytree(assets_dir() / "profiles", copy / "profiles")
    data = json.loads((copy / "profiles" / "prior.json").read_text())
    monkeypatch.setattr(profiles, "assets_dir", lambda: copy)
    (copy / "profiles" / "prior.json").write_text(json.dumps({k: v for k, v in data.items() if k != "fit"}))
    assert load_profile("prior").fit == "response_fit.json"
    (copy / "profiles" / "prior.json").write_text(json.dumps({**data, "fit": "response_fit_v2.json"}))
    allowed = r"fit must be one of response_fit\.json, response_fit_captured\.json, got 'response_fit_v2\.json'"
    with pytest.raises(ValueError, match=allowed):
        load_profile("prior")


def test_model_parameters_are_sorted_into_the_beetle_and_its_capture_or_refused_by_name():
    assert split_overrides({"yaw_rate_scale": 1.2, "mislabel_fraction": 0.3}) == (
        {"yaw_rate_scale": 1.2},
        {"mislabel_fraction": 0.3},
    )
    with pytest.raises(ValueError, match=r"unknown model parameters \['yaw_rate'\].*mislabel_fraction"):
        split_overrides({"yaw_rate": 1.0})
    _, capture = model_params("prior", {"mislabel_fraction": 0.25})
    assert capture.mislabel_fraction == 0.25


def test_a_bad_profile_is_refused_by_name(tmp_path):
    with pytest.raises(ValueError, match="--profile must be one of s1, prior, calibrated, got 'best'"):
        load_profile("best")
    with pytest.raises(
        ValueError, match=r"antenna_miss_probability \+ antenna_stop_probability \+ antenna_backup_probability must be"
    ):
        ResponseParams(antenna_miss_probability=0.7, antenna_stop_probability=0.5)


def test_every_beetle_builder_takes_the_profile():
    from beetle_sim.envs import SinePathEnv
    from beetle_sim.envs.batched import BatchedReducedEnv
    from beetle_sim.envs.session import ProtocolEnv
    from beetle_sim.experiments.protocol import SweepConfig, TrialBatch

    prior = load_response_params(profile="prior")
    assert SinePathEnv(backend="reduced", profile="prior").beetle.batch.params == prior
    assert ProtocolEnv(backend="reduced", profile="prior").beetle.batch.params == prior
    assert BatchedReducedEnv(2, profile="prior").task.beetles.params == prior
    batch = TrialBatch(SweepConfig(backend="reduced", profile="prior"))
    assert batch.task.beetles.params == prior
    assert batch.task.spec.mocap == model_params("prior")[1]  # the profile's capture too
    batch.close()
    batch = TrialBatch(SweepConfig(backend="reduced", profile="prior", response_overrides={"mislabel_fraction": 0.0}))
    assert batch.task.spec.mocap.mislabel_fraction == 0.0 and batch.task.beetles.params == prior
    batch.close()
    assert SinePathEnv(backend="reduced", profile="prior").task.spec.mocap.mislabel_fraction == 0.5
    assert BatchedReducedEnv(2, profile="prior").task.spec.mocap.mislabel_fraction == 0.5
    with pytest.raises(ValueError, match="--profile must be one of"):
        SweepConfig(profile="best")


def test_an_escaping_beetle_runs_on_and_answers_nothing(params):
    p = replace(params, rest_activity=0.1, run_tau_s=1.0, escape_rate_per_s=0.2, escape_median_s=60.0)
    model = _model(p, rows=40)
    rows = np.arange(40)
    _, speed = model.advance(rows, np.full(40, 5000))  # 10 s: most beetles have started an escape
    escaping = model._escaping.copy()
    assert 0.6 < escaping.mean() < 1.0
    free = model.free_speed
    assert np.allclose(speed[escaping, -1], free[escaping])  # full speed, long after any stimulus
    assert np.all(speed[~escaping, -1] < 0.2 * free[~escaping])  # the others rest
    yaw, _ = model.deliver(rows, [AntennaStimulus("left", 30.0)] * 40)
    assert np.all(yaw[escaping] == 0.0) and np.all(yaw[~escaping] < 0.0)
    fast = _model(replace(p, escape_speed_mm_s=45.0), rows=40)  # an escape run at its own speed
    _, fast_speed = fast.advance(rows, np.full(40, 5000))
    assert np.array_equal(fast._escaping, escaping)  # the same bouts: the speed draws nothing
    assert np.allclose(fast_speed[escaping, -1], free[escaping] * 45.0 / p.free_speed_mm_s)
    assert np.array_equal(fast_speed[~escaping], speed[~escaping])


@pytest.mark.parametrize("chance", [1.0, 0.5])
def test_an_escaping_beetle_answers_at_the_escape_answer_probability(params, chance):
    """An escape that may answer (``escape_answer_probability``) turns as a walking beetle would;
    the chance draws from its own stream, so the bouts and the answers of beetles that are not
    escaping stay what they were."""
    p = replace(params, rest_activity=0.1, run_tau_s=1.0, escape_rate_per_s=0.2, escape_median_s=60.0)
    deaf, answering = _model(p, rows=60), _model(replace(p, escape_answer_probability=chance), rows=60)
    rows = np.arange(60)
    for model in (deaf, answering):
        model.advance(rows, np.full(60, 5000))
    escaping = deaf._escaping.copy()
    assert np.array_equal(answering._escaping, escaping) and escaping.sum() > 30
    stimuli = [AntennaStimulus("left", 30.0)] * 60
    quiet, yaw = deaf.deliver(rows, stimuli)[0], answering.deliver(rows, stimuli)[0]
    assert np.array_equal(yaw[~escaping], quiet[~escaping]) and np.all(quiet[escaping] == 0.0)
    assert np.array_equal(deaf.last_answer, np.where(escaping, ESCAPING, ANSWERED))
    answered = yaw[escaping] < 0.0
    if chance == 1.0:
        assert answered.all()
    else:
        assert 0.25 < answered.mean() < 0.75
    walking = _model(replace(p, escape_rate_per_s=0.0), rows=60)  # what an answer is: the walk's turn
    walking.advance(rows, np.full(60, 5000))
    turn = walking.deliver(rows, stimuli)[0]
    assert np.allclose(yaw[escaping][answered], turn[escaping][answered])


def test_the_gain_sd_scale_scales_the_spread_of_the_responses(params):
    """``gain_sd_scale`` multiplies the fitted log-SDs: the beetles' gains spread by that much in
    the log, their mean unchanged (mean-1 lognormals); at 1 every draw is the fit's."""
    base = [draw_traits(params, k).antenna_gain for k in range(4000)]
    half = [draw_traits(replace(params, gain_sd_scale=0.5), k).antenna_gain for k in range(4000)]
    same = [draw_traits(replace(params, gain_sd_scale=1.0), k).antenna_gain for k in range(50)]
    assert same == base[:50]
    for side in (0, 1):
        wide, narrow = np.log([g[side] for g in base]), np.log([g[side] for g in half])
        assert np.std(narrow) == pytest.approx(0.5 * np.std(wide), rel=1e-9)
        assert np.mean(np.exp(narrow)) == pytest.approx(1.0, abs=0.03)
    with pytest.raises(ValueError, match="gain_sd_scale"):
        replace(params, gain_sd_scale=-0.1)
    with pytest.raises(ValueError, match="escape_answer_probability"):
        replace(params, escape_answer_probability=1.5)


def test_a_turn_that_outlasts_its_train_goes_on_past_table_s1s_window(params):
    """``decay_tau_s``: how long a turn goes on after its 400 ms train. Table S1's 0.6 s window
    sees almost all of a turn that ends with its train, and only part of one that fades slowly."""
    window, full = 0.6, 3.0
    seen = {}
    for tau in (0.08, 0.4):
        model = _model(replace(params, decay_tau_s=tau))
        model.deliver([0], [AntennaStimulus("left", 30.0)])
        yaw, _ = model.advance([0], [round(full / DT)])
        heading = np.cumsum(yaw[0]) * DT  # the s1 beetle, wander off: the turn alone
        seen[tau] = heading[round(window / DT) - 1] / heading[-1]
        kernel = (params.latency_s, params.rise_tau_s, 0.4, tau)
        assert seen[tau] == pytest.approx(
            train_response_integral(window, *kernel) / train_response_integral(full, *kernel), rel=0.01
        )
    assert seen[0.08] > 0.95 and seen[0.4] < 0.7


def test_an_antenna_stimulus_can_make_the_beetle_back_up_instead_of_turning(params):
    p = replace(params, antenna_backup_probability=0.3, habituation_per_stimulus=0.0, rest_activity=1.0)
    model = _model(p, rows=400)
    rows = np.arange(400)
    yaw, _ = model.deliver(rows, [AntennaStimulus("left", 25.0)] * 400)
    backed = model.last_answer == BACKED
    assert np.array_equal(backed, yaw == 0.0) and not np.any(model.last_answer == MISSED)
    assert abs(backed.mean() - 0.3) < 4 * np.sqrt(0.3 * 0.7 / 400)
    turn, speed = model.advance(rows, np.full(400, round(0.3 / DT)))
    # on the plateau of the train's kernel a backing beetle walks backwards at backup_speed_mm_s
    assert speed[backed, -1] == pytest.approx(-p.backup_speed_mm_s, rel=0.01)
    assert np.all(speed[~backed, -1] > 0) and np.all(np.abs(turn[backed]) == 0.0)
    _, speed = model.advance(rows, np.full(400, round(2.0 / DT)))
    assert np.all(speed[:, -1] > 0)  # and it walks forwards again once the kernel has decayed
    with pytest.raises(ValueError, match=r"antenna_backup_probability must be at most 1, got 0.5 \+ 0.3 \+ 0.4"):
        replace(params, antenna_miss_probability=0.5, antenna_stop_probability=0.3, antenna_backup_probability=0.4)
    with pytest.raises(ValueError, match="backup_speed_mm_s"):
        replace(params, backup_speed_mm_s=-1.0)
