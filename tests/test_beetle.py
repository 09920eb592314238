"""The stimulus-driven physical beetle: responses realised by the MuJoCo body."""

import hashlib
import math
from dataclasses import replace

import numpy as np
import pytest

from beetle_sim import AntennaStimulus, ElytraStimulus
from beetle_sim.beetle import Beetle
from beetle_sim.response import load_response_params
from beetle_sim.walker import window_speed


@pytest.fixture(scope="module")
def beetle():
    return Beetle()


@pytest.fixture(scope="module")
def quiet_beetle():
    """Free behaviour switched off, so single stimuli can be judged alone."""
    params = replace(load_response_params(), wander_yaw_sd_deg_s=0.0, pause_rate_per_s=0.0)
    return Beetle(params=params)


def _turn_deg(beetle, stimulus) -> float:
    beetle.advance(0.5)
    beetle.stimulate(stimulus)
    pose = beetle.advance(0.6).pose
    heading = np.unwrap(pose.heading_rad)
    return math.degrees(heading[-1] - heading[0])


@pytest.mark.parametrize(("side", "sign"), [("right", 1.0), ("left", -1.0)])
def test_stimulus_turns_the_body_to_the_contralateral_side(quiet_beetle, side, sign):
    quiet_beetle.select(0)
    quiet_beetle.start_trial(seed=0)
    assert sign * _turn_deg(quiet_beetle, AntennaStimulus(side, 30.0)) > 10.0


def test_higher_frequency_turns_more_on_average(beetle):
    means = {}
    for freq in (12.0, 38.0):
        beetle.select(1)
        beetle.start_trial(seed=3)
        angles = [abs(_turn_deg(beetle, AntennaStimulus(("left", "right")[k % 2], freq))) for k in range(8)]
        means[freq] = np.mean(angles)
    assert means[38.0] > 1.3 * means[12.0]


def test_elytra_stimulation_speeds_the_body_up(quiet_beetle):
    quiet_beetle.select(2)
    quiet_beetle.start_trial(seed=1)
    before = quiet_beetle.advance(1.0).pose
    quiet_beetle.stimulate(ElytraStimulus())
    after = quiet_beetle.advance(0.5).pose
    v_before = window_speed(before.time_s, before.x_mm, before.y_mm)[-250:].mean()
    v_after = window_speed(after.time_s, after.x_mm, after.y_mm).mean()
    assert v_after - v_before > 15.0


def _episode(beetle, beetle_id, seed) -> str:
    beetle.select(beetle_id)
    beetle.start_trial(seed=seed)
    beetle.advance(1.0)
    beetle.stimulate(AntennaStimulus("right", 25.0))
    beetle.advance(1.0)
    beetle.stimulate(ElytraStimulus())
    pose = beetle.advance(1.0).pose
    return hashlib.sha256(np.stack([pose.x_mm, pose.y_mm, pose.heading_rad]).tobytes()).hexdigest()


def test_same_beetle_and_seed_reproduce_and_ids_differ(beetle):
    assert _episode(beetle, 4, 9) == _episode(beetle, 4, 9)
    assert _episode(beetle, 4, 9) != _episode(beetle, 5, 9)
    assert _episode(beetle, 4, 9) != _episode(beetle, 4, 10)


def test_session_survives_between_trials_and_a_new_session_resets(beetle):
    beetle.select(6)
    beetle.start_trial(seed=0)
    for k in range(30):
        beetle.stimulate(AntennaStimulus("left" if k % 2 else "right", 25.0))
        beetle.advance(1.0)
    tired = dict(beetle.session.responsiveness)
    beetle.start_trial(seed=1, rest_s=300.0)
    assert tired["right"] < beetle.session.responsiveness["right"] < 1.0
    beetle.select(6, new_session=True)
    assert beetle.session.responsiveness["right"] == 1.0
