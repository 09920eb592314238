"""The response model alone (no physics): individuality, attenuation, recovery, determinism."""

import json
import math

import numpy as np
import pytest

from beetle_sim import AntennaStimulus, ElytraStimulus
from beetle_sim.response import (
    ResponseModel,
    ResponseParams,
    SessionState,
    draw_traits,
    load_response_params,
    lognormal_unit,
    train_response,
    train_response_integral,
)


@pytest.fixture(scope="module")
def params():
    return load_response_params(profile="s1")  # the fit alone


def test_same_id_same_beetle_and_ids_differ(params):
    assert draw_traits(params, 3) == draw_traits(params, 3)
    assert draw_traits(params, 3) != draw_traits(params, 4)
    assert draw_traits(params, 3, population_seed=1) != draw_traits(params, 3)


def test_population_spread_matches_the_assumed_inter_beetle_share(params):
    gains = np.array([draw_traits(params, k).antenna_gain for k in range(2000)])
    expected = [math.sqrt(params.inter_beetle_fraction) * sd for sd in params.gain_log_sd]
    assert np.allclose(np.log(gains).std(axis=0), expected, rtol=0.08)
    assert np.allclose(gains.mean(axis=0), 1.0, atol=0.05)


@pytest.mark.parametrize("rho", [0.0, 0.6, 1.0])
def test_antenna_sides_correlate_as_assumed(params, rho):
    varied = ResponseParams(**{**params.to_dict(), "antenna_side_correlation": rho})
    z = np.log([draw_traits(varied, k).antenna_gain for k in range(3000)])
    assert np.corrcoef(z.T)[0, 1] == pytest.approx(rho, abs=0.05)
    expected = [math.sqrt(params.inter_beetle_fraction) * sd for sd in params.gain_log_sd]
    assert np.allclose(z.std(axis=0), expected, rtol=0.08)  # the marginals do not change
    if rho == 0.0:  # the default draws the population it always drew: two independent draws in turn
        for k in range(5):
            rng = np.random.default_rng([0, k, 0xBEE7])
            before = tuple(float(lognormal_unit(rng, sd)) for sd in expected)
            assert draw_traits(varied, k).antenna_gain == before


def test_every_assumption_has_its_own_docstring():
    import inspect

    from beetle_sim.experiments.report import field_docstring
    from beetle_sim.response import FITTED_FIELDS

    source = inspect.getsource(ResponseParams)
    names = [f for f in ResponseParams.__dataclass_fields__ if f not in FITTED_FIELDS]
    docs = {name: field_docstring(source, name) for name in names}
    assert all(docs.values()), [n for n, d in docs.items() if not d]
    assert len(set(docs.values())) == len(docs)  # none borrows the next field's


def test_many_stimuli_attenuate_and_rest_restores_part(params):
    traits = draw_traits(params, 0)
    session = SessionState()
    clock, first = 0.0, None
    for k in range(120):  # alternating sides: habituation only, no unilateral block
        m = session.register(AntennaStimulus("left" if k % 2 else "right", 25.0), clock, params, traits)
        first = m if first is None else first
        clock += 2.0
    tired = session.responsiveness["right"]
    assert tired < 0.95 * first
    session.rest(300.0, params)
    rested = session.responsiveness["right"]
    assert tired < rested < 1.0  # part, not all, comes back in a 5-minute rest


def test_consecutive_stimuli_on_one_antenna_block_it(params):
    traits = draw_traits(params, 0)
    session = SessionState()
    multipliers = [session.register(AntennaStimulus("left", 25.0), 1.5 * k, params, traits) for k in range(15)]
    assert multipliers[0] > 0.95
    assert multipliers[14] < 0.25  # 2.5: trials with >= 15 such stimuli were excluded
    after_other = session.register(AntennaStimulus("right", 25.0), 23.0, params, traits)
    assert after_other > 0.9  # the other antenna still answers
    relapse = session.register(AntennaStimulus("left", 25.0), 24.0, params, traits)
    assert relapse > 0.9  # and the run is broken


def test_response_rises_within_100_ms_and_decays_after_the_train(params):
    t = np.linspace(0.0, 1.0, 1001)
    r = train_response(t, params.latency_s, params.rise_tau_s, 0.4, params.decay_tau_s)
    assert r[100] >= 0.95 * r[399]  # 95 % of the plateau by 100 ms (Fig. 1D)
    assert r[700] < 0.05
    integral = train_response_integral(0.6, params.latency_s, params.rise_tau_s, 0.4, params.decay_tau_s)
    assert integral == pytest.approx(np.trapezoid(r[:601], t[:601]), rel=1e-3)


class _One:
    """One row of the batched ResponseModel, with the one-trial calls these tests make."""

    def __init__(self, params, seed):
        self.model = ResponseModel(params, SessionState(), 0.002)
        self.model.set_traits(0, draw_traits(params, 0))
        self.model.start_trial(0, np.random.default_rng(seed))

    def advance(self, n):
        yaw, speed = self.model.advance([0], [n])
        return yaw[0], speed[0]

    def deliver(self, stimulus):
        return self.model.deliver([0], [stimulus])


def _model(params, seed=0):
    return _One(params, seed)


def test_commanded_turn_is_contralateral_and_graded(params):
    quiet = ResponseParams(**{**params.__dict__, "wander_yaw_sd_deg_s": 0.0, "pause_rate_per_s": 0.0})
    turns = {}
    for side in ("left", "right"):
        for freq in (12.0, 38.0):
            model = _model(quiet)
            model.advance(100)
            model.deliver(AntennaStimulus(side, freq))
            yaw, _ = model.advance(300)
            turns[side, freq] = yaw.sum() * 0.002
    assert turns["right", 12.0] > 0 > turns["left", 12.0]
    assert turns["right", 38.0] > turns["right", 12.0]
    assert turns["left", 38.0] < turns["left", 12.0]


def test_elytra_raise_the_commanded_speed(params):
    model = _model(params)
    _, before = model.advance(250)
    model.deliver(ElytraStimulus())
    _, after = model.advance(250)
    assert after.mean() - before.mean() > 20.0


def test_output_does_not_depend_on_chunking(params):
    busy = ResponseParams(**{**params.__dict__, "pause_rate_per_s": 2.0, "pause_mean_s": 0.2})  # many pauses
    a, b = _model(busy, seed=5), _model(busy, seed=5)
    yaw_a, speed_a = a.advance(1000)
    assert np.any(speed_a == 0.0)  # pauses did happen
    parts = [b.advance(n) for n in (1, 299, 400, 300)]
    assert np.array_equal(yaw_a, np.concatenate([p[0] for p in parts]))
    assert np.array_equal(speed_a, np.concatenate([p[1] for p in parts]))


def test_bad_parameters_and_files_give_clear_errors(tmp_path, params):
    with pytest.raises(ValueError, match=r"ResponseParams.latency_s must be in \[0.0, 0.5\], got 2.0"):
        ResponseParams(latency_s=2.0)
    with pytest.raises(ValueError, match="gain_log_sd must be a"):
        ResponseParams(gain_log_sd=(0.5,))
    with pytest.raises(ValueError, match="beetle_id must be an integer >= 0"):
        draw_traits(params, -1)
    with pytest.raises(FileNotFoundError, match="beetle-sim fit"):
        load_response_params(tmp_path / "missing.json")
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps({"something": 1}))
    with pytest.raises(ValueError, match="not a beetle-sim fit file"):
        load_response_params(broken)
    with pytest.raises(ValueError, match="stimulus must be an AntennaStimulus or ElytraStimulus"):
        _model(params).deliver("left")
