"""Stimulus types: the paper's defaults, pulse trains, electrode sites, clear errors."""

import math

import numpy as np
import pytest

from beetle_sim import AntennaStimulus, ElytraStimulus
from beetle_sim.body import build_scene_spec


def test_antenna_defaults_and_pulse_train():
    stim = AntennaStimulus("right", 20.0)
    assert (stim.voltage_v, stim.pulse_width_s, stim.duration_s) == (2.5, 0.002, 0.4)
    assert np.allclose(stim.pulse_times(), np.arange(8) * 0.05)
    assert stim.turn_sign == 1.0 and AntennaStimulus("left", 20.0).turn_sign == -1.0


def test_elytra_defaults_and_pulse_train():
    stim = ElytraStimulus()
    assert (stim.voltage_v, stim.frequency_hz, stim.duration_s, stim.duty_cycle) == (2.5, 20.0, 0.2, 0.5)
    assert np.allclose(stim.pulse_times(), [0.0, 0.05, 0.1, 0.15])
    assert stim.pulse_width_s == pytest.approx(0.025)


def test_electrode_sites_exist_on_the_body():
    model = build_scene_spec().compile()
    for stim in (AntennaStimulus("left"), AntennaStimulus("right"), ElytraStimulus()):
        for site in stim.electrode_sites:
            model.site(site)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: AntennaStimulus("up"), "AntennaStimulus.side must be 'left' or 'right', got 'up'"),
        (
            lambda: AntennaStimulus("left", 5.0),
            "AntennaStimulus.frequency_hz must be in [10.0, 40.0], got 5.0",
        ),
        (lambda: AntennaStimulus("left", 41), "AntennaStimulus.frequency_hz must be in [10.0, 40.0], got 41"),
        (
            lambda: AntennaStimulus("left", math.nan),
            "AntennaStimulus.frequency_hz must be in [10.0, 40.0], got nan",
        ),
        (
            lambda: AntennaStimulus("left", "20"),
            "AntennaStimulus.frequency_hz must be a number in [10.0, 40.0]",
        ),
        (lambda: AntennaStimulus("left", True), "AntennaStimulus.frequency_hz must be a number"),
        (
            lambda: AntennaStimulus("left", 20.0, voltage_v=9.0),
            "AntennaStimulus.voltage_v must be in [0.1, 5.0]",
        ),
        (
            lambda: AntennaStimulus("left", 40.0, pulse_width_s=0.02),
            "AntennaStimulus.pulse_width_s must be in",
        ),
        (
            lambda: ElytraStimulus(duty_cycle=1.5),
            "ElytraStimulus.duty_cycle must be in [0.01, 0.99], got 1.5",
        ),
        (lambda: ElytraStimulus(duration_s=-0.1), "ElytraStimulus.duration_s must be in"),
    ],
)
def test_bad_stimuli_raise_clear_errors(build, message):
    with pytest.raises(ValueError) as err:
        build()
    assert message in str(err.value)
