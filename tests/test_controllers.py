"""The paper's controller and the baselines: the law, the carrot, the side, the thrust."""

import math

import numpy as np
import pytest

from beetle_sim.controllers import (
    FixedStimulusController,
    NoStimulation,
    PController,
    RandomController,
    act_many,
    carrot,
)
from beetle_sim.envs import Path, SinePathEnv
from beetle_sim.envs.sine_path import OBS_INDEX, OBSERVATION

SCALE = np.array([s for _, _, s in OBSERVATION])


def _obs(x, y, heading_deg):
    values = np.zeros(len(OBSERVATION))
    values[OBS_INDEX["x"]], values[OBS_INDEX["y"]] = x, y
    values[OBS_INDEX["cos_heading"]] = math.cos(math.radians(heading_deg))
    values[OBS_INDEX["sin_heading"]] = math.sin(math.radians(heading_deg))
    return (values / SCALE).astype(np.float32)


@pytest.fixture
def straight():
    return Path([[-400.0, 0.0], [400.0, 0.0]])


@pytest.mark.parametrize(("kp", "theta", "hz"), [(0.25, 30, 10), (0.25, 120, 30), (0.5, 50, 25), (0.75, 60, 40)])
def test_proportional_law(straight, kp, theta, hz):
    assert PController(straight, kp=kp).frequency(theta) == hz


def test_carrot_is_on_the_path_ahead_at_the_radius(straight):
    target, arc = carrot(straight, (0.0, 30.0), 60.0)
    assert np.allclose(target, [60.0, 0.0], atol=0.5) and arc == pytest.approx(460.0, abs=0.5)
    target, _ = carrot(straight, (390.0, 0.0), 60.0)
    assert np.allclose(target, [400.0, 0.0])  # past the end: the destination


def test_steers_towards_the_target_and_accelerates_when_aligned(straight):
    controller = PController(straight, kp=0.5, lookahead_mm=60.0)
    env = SinePathEnv(action_type="continuous", waypoints_mm=straight.points)
    left = env.decode_action(controller.act(_obs(0.0, -60.0, 0.0)))  # target up-left: 45 deg
    # 0.5 x 45 = 22.5 Hz, rounded to whole hertz (ties to even): 22 Hz, through the right antenna.
    assert left.kind == "antenna" and left.side == "right" and left.frequency_hz == pytest.approx(22.0, abs=1e-6)
    controller.reset()
    right = env.decode_action(controller.act(_obs(0.0, 60.0, 0.0)))
    assert right.kind == "antenna" and right.side == "left"
    controller.reset()
    assert env.decode_action(controller.act(_obs(0.0, 5.0, 0.0))).kind == "elytra"


def test_target_is_kept_until_nearly_reached(straight):
    controller = PController(straight, lookahead_mm=60.0, arrive_mm=20.0)
    controller.act(_obs(0.0, 30.0, 0.0))
    first = controller.target_mm.copy()
    controller.act(_obs(10.0, 30.0, 0.0))
    assert np.array_equal(controller.target_mm, first)
    controller.act(_obs(50.0, 5.0, 0.0))
    assert not np.array_equal(controller.target_mm, first)


def test_baselines(straight):
    fixed = FixedStimulusController(straight, frequency_hz=25.0)
    env = SinePathEnv(action_type="continuous", waypoints_mm=straight.points)
    assert env.decode_action(fixed.act(_obs(0.0, -60.0, 0.0))).frequency_hz == pytest.approx(25.0)
    assert env.decode_action(NoStimulation().act(_obs(0.0, 0.0, 0.0))) is None
    a, b = RandomController(3), RandomController(3)
    assert all(np.array_equal(a.act(None), b.act(None)) for _ in range(10))
    with pytest.raises(ValueError, match=r"PController\.kp"):
        PController(straight, kp=-1.0)


def test_a_batch_of_controllers_acts_as_each_alone():
    """``act_many`` (the sweep's one call per decision) gives every controller, P-controllers on
    either direction of the path with their own gains and look-aheads among others, exactly the
    actions and targets it reaches acting alone, step after step; 40 rows, so the batch's
    projections take the k-d tree and the single ones do not."""
    import copy

    sine = Path.sine()
    paths = (sine, sine.reversed())
    rng = np.random.default_rng(7)
    batch = []
    for j in range(40):
        path = paths[j % 2]
        if j % 10 == 9:
            batch.append(NoStimulation() if j % 20 == 9 else RandomController(j))
        elif j % 7 == 3:
            batch.append(FixedStimulusController(path, frequency_hz=30.0, lookahead_mm=40.0))
        else:
            batch.append(PController(path, kp=(0.25, 0.5, 0.75)[j % 3], lookahead_mm=(60.0, 30.0)[j % 4 == 1]))
    alone = copy.deepcopy(batch)
    arc = rng.uniform(0, sine.length_mm, len(batch))
    for _ in range(25):
        arc = np.minimum(arc + rng.uniform(0, 40, len(batch)), sine.length_mm)
        xy = sine.point_at(arc) + rng.normal(0, 30, (len(batch), 2))
        obs = np.stack([_obs(x, y, h) for (x, y), h in zip(xy, rng.uniform(-180, 180, len(batch)), strict=True)])
        together = act_many(batch, obs)
        for c, twin, action, o in zip(batch, alone, together, obs, strict=True):
            assert np.array_equal(action, twin.act(o))
            if isinstance(c, PController):
                assert np.array_equal(c.target_mm, twin.target_mm) and c.target_arc_mm == twin.target_arc_mm
                assert c.last_theta_deg == twin.last_theta_deg


class _Payload:
    """Unpickling this touches a file: the stand-in for code an archive's author runs on you."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (type(self.marker).touch, (self.marker,))


def _poisoned(tmp_path, key: str):
    import base64
    import json
    import pickle
    import zipfile

    from beetle_sim.model_files import assets_dir

    marker = tmp_path / f"ran_{key}"
    source, target = assets_dir() / "policies" / "ppo_sine_path.zip", tmp_path / f"poisoned_{key}.zip"
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for name in src.namelist():
            content = src.read(name)
            if name == "data":
                data = json.loads(content)
                entry = dict(data.get(key, {":type:": "<class 'object'>"}))
                entry[":serialized:"] = base64.b64encode(pickle.dumps(_Payload(marker))).decode()
                data[key] = entry
                content = json.dumps(data).encode()
            dst.writestr(name, content)
    return target, marker


@pytest.mark.parametrize("key", ["observation_space", "policy_class", "ep_info_buffer", "lr_schedule"])
def test_a_policy_archive_runs_none_of_its_pickles(tmp_path, key):
    from beetle_sim.controllers.policy import PolicyController

    archive, marker = _poisoned(tmp_path, key)
    controller = PolicyController(archive)
    assert controller.action_type == "discrete"
    assert not marker.exists()  # loaded, and the payload never ran


def test_a_policy_archive_with_an_unknown_pickle_is_refused(tmp_path):
    from beetle_sim.controllers.policy import PolicyController

    archive, marker = _poisoned(tmp_path, "surprise")
    with pytest.raises(ValueError, match=r"pickled entries surprise .* refused"):
        PolicyController(archive)
    assert not marker.exists()
