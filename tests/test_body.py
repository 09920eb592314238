"""The MuJoCo body: counts, mass, assets in sync with the builder, clear errors for bad input."""

import math

import mujoco
import numpy as np
import pytest

from beetle_sim.anatomy import LEG_NAMES, Anatomy, LegGeometry, Payload
from beetle_sim.body import SimOptions, actuator_names, build_beetle_spec, build_scene_spec
from beetle_sim.gait import GaitParams
from beetle_sim.kinematics import LegKinematics
from beetle_sim.model_files import assets_dir, export_xml, load_model


def test_scene_compiles_with_pinned_counts():
    model = build_scene_spec().compile()
    counts = {
        "nq": model.nq,
        "nv": model.nv,
        "nu": model.nu,
        "njnt": model.njnt,
        "nbody": model.nbody,
        "ngeom": model.ngeom,
        "nsite": model.nsite,
        "nkey": model.nkey,
    }
    assert counts == {
        "nq": 25,
        "nv": 24,
        "nu": 18,
        "njnt": 19,
        "nbody": 27,
        "ngeom": 37,
        "nsite": 15,
        "nkey": 1,
    }


def test_names_resolve():
    model = build_scene_spec().compile()
    for name in actuator_names():
        assert model.actuator(name).trnid[0] == model.joint(name).id
    for leg in LEG_NAMES:
        model.geom(f"foot_{leg}")
    for site in (
        "electrode_antenna_left",
        "electrode_antenna_right",
        "electrode_pronotum",
        "electrode_elytron_left",
        "electrode_elytron_right",
    ):
        model.site(site)
    for body in ("head", "pronotum", "elytra", "abdomen", "antenna_left", "antenna_right", "thorax"):
        model.body(body)


@pytest.mark.parametrize(
    ("payload", "extra_g"), [(Payload.NONE, 0.0), (Payload.MARKERS, 0.020), (Payload.BACKPACK, 0.45)]
)
def test_mass_is_beetle_plus_payload(payload, extra_g):
    model = build_scene_spec(Anatomy(payload=payload)).compile()
    total = model.body_subtreemass[model.body("thorax").id]
    feet = 6 * 1e-4
    assert total == pytest.approx(0.5 + extra_g + feet, abs=1e-9)
    assert 0.4 <= total - extra_g <= 0.6


def test_inertia_is_that_of_a_beetle_sized_body():
    model = build_scene_spec(Anatomy(payload=Payload.NONE)).compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    dof = model.jnt_dofadr[model.joint("root").id]
    rotational = np.diag(full[dof + 3 : dof + 6, dof + 3 : dof + 6])  # about the thorax, g·mm²
    # Same order as a uniform 0.5 g ellipsoid of 25 x 8 x 6 mm; the sprawled legs raise roll.
    m, a, b, c = 0.5, 12.5, 4.0, 3.0
    ellipsoid = np.array([m * (b * b + c * c), m * (a * a + c * c), m * (a * a + b * b)]) / 5
    assert np.all(rotational > 0.3 * ellipsoid)
    assert np.all(rotational < 3.0 * ellipsoid)


def test_committed_assets_match_builder():
    for name, text in export_xml().items():
        committed = (assets_dir() / name).read_text()
        assert committed == text, f"assets/{name} is stale: run `beetle-sim build-assets`"


@pytest.mark.parametrize("name", ["beetle.xml", "scene.xml"])
def test_assets_load_with_plain_mujoco(name):
    model = mujoco.MjModel.from_xml_path(str(assets_dir() / name))
    mass = model.body_subtreemass[model.body("thorax").id]
    assert 0.4 <= mass - 0.020 - 6e-4 + 1e-12 <= 0.6


def test_load_model_errors_are_clear(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_model(tmp_path / "missing.xml")
    corrupt = tmp_path / "corrupt.xml"
    corrupt.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(ValueError, match="not a valid MJCF"):
        load_model(corrupt)


def test_stand_keyframe_puts_feet_on_the_floor():
    model = build_scene_spec().compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    for leg in LEG_NAMES:
        assert data.geom(f"foot_{leg}").xpos[2] == pytest.approx(Anatomy().foot_radius_mm, abs=1e-6)


def test_inverse_kinematics_round_trips():
    kin = LegKinematics(Anatomy())
    rng = np.random.default_rng(0)
    # Joint angles of a walking leg (knee bent, femur raised): feet there map back exactly.
    low, high = np.radians([-30.0, 0.0, 30.0]), np.radians([30.0, 50.0, 110.0])
    angles = rng.uniform(low, high, (200, 6, 3)).reshape(200, 18)
    assert np.allclose(kin.inverse(kin.forward(angles)), angles, atol=1e-9)


def test_stroke_envelope_stays_within_reach():
    kin = LegKinematics(Anatomy())
    half = GaitParams().max_stroke_mm / 2  # the full stroke at maximum drive
    for dx in (-half, half):
        feet = kin.neutral_foot + np.array([dx, 0.0, -0.4])
        assert np.allclose(kin.forward(kin.inverse(feet)), feet, atol=1e-9)


@pytest.mark.parametrize(
    ("build", "field", "pattern"),
    [
        (lambda: Anatomy(body_mass_g=0.0), "body_mass_g", r"\[0.05, 5.0\], got 0.0"),
        (lambda: Anatomy(body_mass_g=math.nan), "body_mass_g", "nan"),
        (lambda: LegGeometry(1.0, -4.0, 5.0, (0, 2, -1), 0.0, (0, 10)), "femur_mm", "> 0, got -4.0"),
        (lambda: Anatomy(abdomen_half_mm=(6.0, 0.0, 2.0)), r"abdomen_half_mm\[y\]", "got 0.0"),
        (lambda: Anatomy(mass_fraction={"head": 1.0}), "mass_fraction", "keys"),
        (lambda: Anatomy(payload="jetpack"), "jetpack", "not a valid Payload"),
        (lambda: SimOptions(timestep_s=0.5), "timestep_s", r"\[0.0001, 0.005\]"),
        (lambda: SimOptions(floor_friction=-1.0), "floor_friction", "got -1.0"),
    ],
)
def test_bad_parameters_raise_clear_errors(build, field, pattern):
    with pytest.raises(ValueError, match=field) as err:
        build()
    assert err.match(pattern)


def test_beetle_alone_has_no_floor():
    model = build_beetle_spec().compile()
    names = {model.geom(i).name for i in range(model.ngeom)}
    assert "floor" not in names
    assert model.nu == 18
