"""Property tests: whatever a user passes, the env and the stimuli either accept it and run, or
refuse it with a ValueError or TypeError (never another exception, never a silent NaN)."""

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beetle_sim.envs import SinePathEnv
from beetle_sim.envs.task import RESET_OPTIONS, decode_action, decode_actions
from beetle_sim.stimuli import AntennaStimulus, ElytraStimulus

ANYTHING = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.complex_numbers(allow_nan=True),
    st.text(max_size=5),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
ACTIONS = st.one_of(
    ANYTHING,
    st.integers(-3, 20),
    st.lists(st.floats(-2, 2), min_size=2, max_size=2).map(lambda v: np.array(v, dtype=np.float32)),
    st.lists(st.integers(-3, 20), min_size=0, max_size=3).map(np.array),
)
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module", params=["discrete", "continuous"])
def env(request):
    return SinePathEnv(backend="reduced", action_type=request.param)


@SETTINGS
@given(action=ACTIONS)
def test_any_action_is_taken_or_refused_clearly(env, action):
    env.reset(seed=0)
    try:
        obs, reward, *_ = env.step(action)
    except (ValueError, TypeError):
        return
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)


PAIRS = st.lists(st.one_of(st.floats(-1.5, 1.5), st.sampled_from([np.nan, np.inf])), min_size=2, max_size=2).map(
    lambda v: np.array(v, dtype=np.float32)
)
"""Continuous actions as the envs' own callers pass them (float32 pairs), some out of range."""


@settings(max_examples=200, deadline=None)
@given(
    action_type=st.sampled_from(["discrete", "continuous"]),
    actions=st.one_of(st.lists(PAIRS, min_size=1, max_size=5), st.lists(ACTIONS, min_size=1, max_size=5)),
)
def test_a_batch_of_actions_decodes_as_each_alone_or_is_refused_as_its_first_bad_one(action_type, actions):
    """The env steps decode their rows' actions as one batch (``decode_actions``: float pairs
    as one array, anything else one by one); whatever the mix, that is each action's own
    decoding, or the first refused action's error."""
    alone = []
    for action in actions:
        try:
            alone.append(decode_action(action_type, action))
        except (ValueError, TypeError) as error:
            with pytest.raises(type(error), match=re.escape(str(error))):
                decode_actions(action_type, actions)
            return
    kinds, frequencies = decode_actions(action_type, actions)
    assert list(zip(kinds.tolist(), frequencies.tolist(), strict=True)) == alone


@SETTINGS
@given(options=st.dictionaries(st.sampled_from([*RESET_OPTIONS, "other"]), ANYTHING, max_size=3))
def test_any_reset_options_are_taken_or_refused_clearly(env, options):
    try:
        obs, _ = env.reset(seed=0, options=options)
    except (ValueError, TypeError):
        return
    assert np.all(np.isfinite(obs))
    obs, reward, *_ = env.step(env.action_space.sample())
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)


KWARGS = ("t_update", "max_time_s", "goal_radius_mm", "lookahead_mm", "path_amplitude_mm", "population_size")


@settings(max_examples=40, deadline=None)
@given(kwargs=st.dictionaries(st.sampled_from(KWARGS), ANYTHING, max_size=2))
def test_any_env_kwargs_are_taken_or_refused_clearly(kwargs):
    try:
        env = SinePathEnv(backend="reduced", **kwargs)
    except (ValueError, TypeError):
        return
    obs, _ = env.reset(seed=0)
    assert np.all(np.isfinite(obs))


@settings(max_examples=200, deadline=None)
@given(side=ANYTHING | st.sampled_from(["left", "right"]), values=st.lists(ANYTHING, max_size=4))
def test_any_stimulus_is_built_or_refused_clearly(side, values):
    for make in (lambda: AntennaStimulus(side, *values), lambda: ElytraStimulus(*values)):
        try:
            stimulus = make()
        except (ValueError, TypeError):
            continue
        assert np.isfinite(stimulus.frequency_hz) and stimulus.duration_s > 0
