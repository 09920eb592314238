"""The MjSpec builder: one place where the beetle and its arena become a MuJoCo model.

``build_beetle_spec`` makes the beetle alone (``assets/beetle.xml``); ``build_scene_spec`` puts it
on the paper's 1200 x 600 mm Styrofoam sheet (``assets/scene.xml``). ``beetle-sim build-assets``
writes both; a test fails if the committed files differ from this builder's output.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from beetle_sim.anatomy import LEG_NAMES, Anatomy, Payload
from beetle_sim.kinematics import LegKinematics, leg_frame_yaw
from beetle_sim.validation import check_range as _check

# Collision bits: only the feet and the body shell touch the floor; nothing collides with itself.
_FLOOR_TYPE, _FLOOR_AFFINITY = 1, 2
_TOUCH_TYPE, _TOUCH_AFFINITY = 2, 0
_PRONOTUM_Z_MM = 0.2  # pronotum centre above the thorax centre; assumption


MAX_TIMESTEP_S = 0.005
"""The largest physics timestep accepted: stable with margin (``SimOptions.timestep_s``)."""


@dataclass(frozen=True)
class SimOptions:
    """Numerical and contact settings of the physics (mm, g, s units)."""

    timestep_s: float = 0.002
    """Chosen by the convergence study (README "Timestep"): half of it changes speed and yaw
    rate by < 10 %. At most ``MAX_TIMESTEP_S``: measured over 5 s at drives (0.6, 0), (0.3, -0.8)
    and (1, 0), 6 ms stayed finite and 8 ms blew up in two of the three (10 ms in all); the
    drive map is calibrated at 2 ms only (at 3 ms full drive already walks 18 % slower)."""
    floor_friction: float = 1.0
    """Tarsus on Styrofoam. Assumption: tarsal claws grip the rough foam, so a Coulomb
    coefficient near 1 (no measurement for Z. morio)."""
    contact_timeconst_s: float = 0.004
    """Contact stiffness (solref). Numerical choice: 2 x timestep, MuJoCo's stable minimum."""
    servo_kp: float = 2.0e5
    """Joint position-servo stiffness, µN·mm/rad. Assumption: stiff enough that a tripod holds
    the body up with < 3 deg of joint sag; muscles are not modelled."""
    servo_damping_ratio: float = 1.0
    """Damping of each joint against its servo and reflected inertia (1 = critical). Applied as
    passive joint damping, which the implicit integrator treats exactly even while the servo
    is saturated (damping inside the actuator made clamped servos blow up under random
    controls)."""
    max_joint_torque: float = 1.0e5
    """Servo torque limit, µN·mm: ~4 body weights at the foot on a 5 mm lever. Assumption
    (insect legs exert several body weights; no Z. morio data); it also keeps violent control
    sequences stable."""
    armature_g_mm2: float = 0.5
    """Joint armature, g·mm². Numerical aid (stands in for the inertia of muscle and apodeme,
    which the rigid segments omit); keeps the servo frequency well below 1/timestep."""
    solver_iterations: int = 20

    def __post_init__(self) -> None:
        _check("SimOptions.timestep_s", self.timestep_s, 1e-4, MAX_TIMESTEP_S)
        _check("SimOptions.floor_friction", self.floor_friction, 0.01, 5.0)
        _check("SimOptions.contact_timeconst_s", self.contact_timeconst_s, 1e-4, 0.1)
        _check("SimOptions.servo_kp", self.servo_kp, 1.0, 1e9)
        _check("SimOptions.servo_damping_ratio", self.servo_damping_ratio, 0.0, 10.0)
        _check("SimOptions.armature_g_mm2", self.armature_g_mm2, 0.0, 1e3)
        _check("SimOptions.max_joint_torque", self.max_joint_torque, 1.0, 1e9)
        _check("SimOptions.solver_iterations", self.solver_iterations, 1, 1000)


@dataclass(frozen=True)
class Arena:
    """The paper's floor: a 120 x 60 cm Styrofoam sheet (2.4, Fig. S1A), centred at the origin."""

    length_mm: float = 1200.0
    width_mm: float = 600.0
    thickness_mm: float = 20.0
    """Assumption: a typical sheet thickness; only its look depends on it."""
    spawn_xy_mm: tuple[float, float] = field(default=(0.0, 0.0))

    def __post_init__(self) -> None:
        _check("Arena.length_mm", self.length_mm, 50.0, 1e5)
        _check("Arena.width_mm", self.width_mm, 50.0, 1e5)
        _check("Arena.thickness_mm", self.thickness_mm, 0.1, 1e3)


def _yaw_quat(angle_rad: float) -> list[float]:
    return [math.cos(angle_rad / 2), 0.0, 0.0, math.sin(angle_rad / 2)]


def _servo_gains(options: SimOptions, inertia_g_mm2: float) -> tuple[float, float]:
    """Servo stiffness and joint damping for a joint of the given reflected inertia, g·mm²."""
    inertia = inertia_g_mm2 + options.armature_g_mm2
    return options.servo_kp, 2.0 * options.servo_damping_ratio * math.sqrt(options.servo_kp * inertia)


def _add_leg(
    spec: mujoco.MjSpec,
    parent: mujoco.MjsBody,
    name: str,
    attach_mm: tuple[float, float, float],
    anatomy: Anatomy,
    options: SimOptions,
    leg_mass_g: float,
) -> None:
    """One leg: coxa (protraction), femur (levation), tibia (flexion), foot contact sphere.

    ``attach_mm`` is the coxa joint in ``parent``'s frame, already mirrored for the side.
    """
    side, index = name[0], int(name[1]) - 1
    geo = anatomy.legs[index]
    lengths = np.array([geo.coxa_mm, geo.femur_mm, geo.tibia_mm])
    masses = leg_mass_g * lengths / lengths.sum()
    radius = (0.45, 0.35, 0.25)  # segment radii, mm; assumption (cuticle tubes of a 25 mm beetle)
    mirror = 1.0 if side == "L" else -1.0

    # In each leg frame x points along the leg; positive angles are protraction, levation and
    # flexion on both sides, so one gait law serves left and right legs.
    coxa = parent.add_body(
        name=f"coxa_{name}",
        pos=list(attach_mm),
        quat=_yaw_quat(leg_frame_yaw(side, geo.rest_azimuth_deg)),
    )
    femur = coxa.add_body(name=f"femur_{name}", pos=[geo.coxa_mm, 0, 0])
    tibia = femur.add_body(name=f"tibia_{name}", pos=[geo.femur_mm, 0, 0])
    # Reflected inertia of the distal chain about each joint (point masses at segment midpoints).
    mid = np.cumsum(lengths) - lengths / 2
    reflected = [
        float(np.sum(masses[k:] * (mid[k:] - np.concatenate([[0], np.cumsum(lengths)])[k]) ** 2)) for k in range(3)
    ]
    joints = (
        (coxa, "coxa", [0, 0, -mirror], anatomy.coxa_range_deg),
        (femur, "femur", [0, -1, 0], anatomy.femur_range_deg),
        (tibia, "tibia", [0, 1, 0], anatomy.tibia_range_deg),
    )
    for (body, joint, axis, limits), length, mass, r, inertia in zip(
        joints, lengths, masses, radius, reflected, strict=True
    ):
        joint_range = [math.radians(limits[0]), math.radians(limits[1])]
        kp, kv = _servo_gains(options, inertia)
        body.add_joint(
            name=f"{joint}_{name}",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=axis,
            range=joint_range,
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            armature=options.armature_g_mm2,
            damping=kv,
        )
        body.add_geom(
            name=f"{joint}_{name}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0, length, 0, 0],
            size=[r, 0, 0],
            mass=mass,
            contype=0,
            conaffinity=0,
            rgba=[0.12, 0.09, 0.07, 1],
        )
        act = spec.add_actuator(name=f"{joint}_{name}", target=f"{joint}_{name}")
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=kp)
        act.ctrlrange = joint_range
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-options.max_joint_torque, options.max_joint_torque]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    tibia.add_geom(
        name=f"foot_{name}",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        pos=[geo.tibia_mm, 0, 0],
        size=[anatomy.foot_radius_mm, 0, 0],
        mass=1e-4,  # the pad's own mass is negligible; MuJoCo needs a positive one
        contype=_TOUCH_TYPE,
        conaffinity=_TOUCH_AFFINITY,
        condim=3,
        friction=[options.floor_friction, 0.005, 0.0001],
        rgba=[0.3, 0.2, 0.15, 1],
    )
    tibia.add_site(name=f"foot_{name}", pos=[geo.tibia_mm, 0, 0], size=[0.1, 0, 0])


def _add_payload(elytra: mujoco.MjsBody, anatomy: Anatomy) -> None:
    payload = Payload(anatomy.payload)
    top = anatomy.elytra_half_mm[2]
    if payload is Payload.MARKERS:
        # Carbon-fibre frame with three 3 mm-radius reflective hemispheres, ~20 mg (2.4, Fig.
        # S1B). The marker layout (a triangle pointing forward) is an assumption.
        frame = elytra.add_body(name="marker_frame", pos=[0, 0, top + 0.5])
        layout = ((6.0, 0.0), (-5.0, 5.0), (-5.0, -5.0))
        each = anatomy.payload_mass_g / 4
        frame.add_geom(
            name="marker_frame",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[6.0, 5.0, 0.2],
            mass=each,
            contype=0,
            conaffinity=0,
            rgba=[0.1, 0.1, 0.1, 0.6],
        )
        for k, (x, y) in enumerate(layout):
            frame.add_geom(
                name=f"marker_{k}",
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                pos=[x, y, 1.0],
                size=[3.0, 0, 0],
                mass=each,
                contype=0,
                conaffinity=0,
                rgba=[0.85, 0.85, 0.9, 1],
            )
            frame.add_site(name=f"marker_{k}", pos=[x, y, 1.0], size=[0.5, 0, 0])
    elif payload is Payload.BACKPACK:
        # 15 x 5 mm stimulator board ~0.25 g and an 8 mAh cell ~0.2 g on the elytra (2.2,
        # Fig. 1A); the 1.5 mm board and 3 mm cell thicknesses are assumptions.
        pack = elytra.add_body(name="backpack", pos=[0, 0, top + 0.75])
        pack.add_geom(
            name="backpack_board",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[7.5, 2.5, 0.75],
            mass=0.25,
            contype=0,
            conaffinity=0,
            rgba=[0.1, 0.4, 0.15, 1],
        )
        pack.add_geom(
            name="backpack_battery",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            pos=[-2.0, 0, 2.25],
            size=[2.5, 1.5, 0],
            mass=0.20,
            contype=0,
            conaffinity=0,
            rgba=[0.6, 0.6, 0.6, 1],
        )


def _body_geom(body, name, half, mass, *, pos=(0, 0, 0), touch=False, rgba=(0.08, 0.06, 0.05, 1)):
    body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_ELLIPSOID,
        pos=list(pos),
        size=list(half),
        mass=mass,
        contype=_TOUCH_TYPE if touch else 0,
        conaffinity=_TOUCH_AFFINITY if touch else 0,
        rgba=list(rgba),
    )


def _add_beetle(spec: mujoco.MjSpec, anatomy: Anatomy, options: SimOptions, pos) -> None:
    parent = spec.worldbody
    m = anatomy.body_mass_g
    f = anatomy.mass_fraction
    thorax = parent.add_body(name="thorax", pos=list(pos))
    thorax.add_freejoint(name="root")
    _body_geom(thorax, "thorax", anatomy.thorax_half_mm, m * f["thorax"])
    thorax.add_site(name="thorax", size=[0.3, 0, 0])

    abdomen = thorax.add_body(name="abdomen", pos=[anatomy.abdomen_x_mm, 0, 0])
    _body_geom(abdomen, "abdomen", anatomy.abdomen_half_mm, m * f["abdomen"], touch=True)

    ex, ez = anatomy.elytra_center_mm
    elytra = thorax.add_body(name="elytra", pos=[ex, 0, ez])
    _body_geom(elytra, "elytra", anatomy.elytra_half_mm, m * f["elytra"], touch=True)
    # Electrodes in the leading-edge vein of each elytron, ~2 mm deep (2.3, Fig. 1B).
    hx, hy, hz = anatomy.elytra_half_mm
    for side, sign in (("left", 1.0), ("right", -1.0)):
        elytra.add_site(
            name=f"electrode_elytron_{side}",
            pos=[0.6 * hx, sign * 0.55 * hy, 0.7 * hz],
            size=[0.2, 0, 0],
            rgba=[0.9, 0.6, 0.1, 1],
        )
    _add_payload(elytra, anatomy)

    pronotum = thorax.add_body(name="pronotum", pos=[anatomy.pronotum_x_mm, 0, _PRONOTUM_Z_MM])
    _body_geom(pronotum, "pronotum", anatomy.pronotum_half_mm, m * f["pronotum"], touch=True)
    # The common electrode is inserted into the pronotum (2.3, Fig. 1B).
    pronotum.add_site(
        name="electrode_pronotum",
        pos=[0, 0, anatomy.pronotum_half_mm[2]],
        size=[0.2, 0, 0],
        rgba=[0.9, 0.6, 0.1, 1],
    )

    head = pronotum.add_body(name="head", pos=[anatomy.head_x_mm - anatomy.pronotum_x_mm, 0, -0.3])
    _body_geom(head, "head", anatomy.head_half_mm, m * f["head"], touch=True)
    hx, hy, hz = anatomy.head_half_mm
    for side, sign in (("left", 1.0), ("right", -1.0)):
        # Electrodes go into the trimmed antenna down to the antennal base (2.3).
        base = [0.6 * hx, sign * 0.6 * hy, 0.3 * hz]
        antenna = head.add_body(name=f"antenna_{side}", pos=base, quat=_yaw_quat(sign * 0.5))
        antenna.add_geom(
            name=f"antenna_{side}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0, anatomy.antenna_length_mm, 0, 0.6],
            size=[0.15, 0, 0],
            mass=m * f["antennae"] / 2,
            contype=0,
            conaffinity=0,
            rgba=[0.1, 0.07, 0.05, 1],
        )
        antenna.add_site(name=f"electrode_antenna_{side}", size=[0.2, 0, 0], rgba=[0.9, 0.6, 0.1, 1])

    leg_mass = m * f["legs"] / len(LEG_NAMES)
    for name in LEG_NAMES:
        ax, ay, az = anatomy.legs[int(name[1]) - 1].attach_mm
        ay = ay if name[0] == "L" else -ay
        if name.endswith("1"):  # front legs hang from the prothorax: express in its frame
            _add_leg(
                spec,
                pronotum,
                name,
                (ax - anatomy.pronotum_x_mm, ay, az - _PRONOTUM_Z_MM),
                anatomy,
                options,
                leg_mass,
            )
        else:
            _add_leg(spec, thorax, name, (ax, ay, az), anatomy, options, leg_mass)


def _set_options(spec: mujoco.MjSpec, options: SimOptions) -> None:
    spec.modelname = "zophobas_morio"
    spec.compiler.degree = False
    spec.option.timestep = options.timestep_s
    spec.option.gravity = [0.0, 0.0, -9810.0]  # mm/s²
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.iterations = options.solver_iterations
    spec.option.ls_iterations = 10
    spec.option.o_solref = [options.contact_timeconst_s, 1.0]
    # Width of the impedance ramp in mm (MuJoCo's default 1e-3 is metres-sized).
    spec.option.o_solimp = [0.9, 0.95, 0.05, 0.5, 2.0]
    spec.option.enableflags |= mujoco.mjtEnableBit.mjENBL_OVERRIDE
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    # Headless rendering here is software GL: no multisampling and coarse tessellation make a
    # frame ~7x cheaper (~50 ms at 640 x 480) with no visible loss from the top-down camera.
    spec.visual.quality.offsamples = 0
    spec.visual.quality.numslices = 8
    spec.visual.quality.numstacks = 4
    spec.stat.meansize = 5.0
    spec.stat.extent = 30.0


def build_beetle_spec(
    anatomy: Anatomy | None = None, options: SimOptions | None = None, pos=(0.0, 0.0, 0.0)
) -> mujoco.MjSpec:
    """The beetle alone, with its 18 joint servos, on no floor."""
    anatomy = anatomy or Anatomy()
    options = options or SimOptions()
    spec = mujoco.MjSpec()
    _set_options(spec, options)
    _add_beetle(spec, anatomy, options, pos)
    return spec


def build_scene_spec(
    anatomy: Anatomy | None = None, options: SimOptions | None = None, arena: Arena | None = None
) -> mujoco.MjSpec:
    """The beetle standing on the paper's Styrofoam sheet; the floor's top face is z = 0."""
    anatomy = anatomy or Anatomy()
    arena = arena or Arena()
    x, y = arena.spawn_xy_mm
    spec = build_beetle_spec(anatomy, options, pos=(x, y, anatomy.stand_height_mm))
    spec.modelname = "zophobas_morio_scene"
    floor = spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[arena.length_mm / 2, arena.width_mm / 2, 10.0],
        contype=_FLOOR_TYPE,
        conaffinity=_FLOOR_AFFINITY,
        rgba=[0.93, 0.93, 0.9, 1],
    )
    floor.friction = [(options or SimOptions()).floor_friction, 0.005, 0.0001]
    spec.worldbody.add_geom(
        name="sheet",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0, 0, -arena.thickness_mm / 2 - 0.01],
        size=[arena.length_mm / 2, arena.width_mm / 2, arena.thickness_mm / 2],
        contype=0,
        conaffinity=0,
        rgba=[0.97, 0.97, 0.95, 1],
    )
    spec.worldbody.add_light(name="top", pos=[0, 0, 1500], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    spec.worldbody.add_camera(name="top_down", pos=[0, 0, 1400], quat=[1, 0, 0, 0], fovy=38.0)  # fits the sheet at 4:3
    _add_stand_keyframe(spec, anatomy, (x, y, anatomy.stand_height_mm))
    return spec


def _add_stand_keyframe(spec: mujoco.MjSpec, anatomy: Anatomy, pos) -> None:
    """Keyframe "stand": the neutral stance, with the servos holding it.

    qpos follows the body tree, not ``LEG_NAMES``, so the angles are placed by joint name.
    """
    stance = LegKinematics(anatomy).inverse(LegKinematics(anatomy).neutral_foot)
    model = spec.compile()
    qpos = model.qpos0.copy()
    root = model.joint("root").qposadr[0]
    qpos[root : root + 7] = [*pos, 1.0, 0.0, 0.0, 0.0]
    ctrl = np.zeros(model.nu)
    for k, name in enumerate(actuator_names()):
        qpos[model.joint(name).qposadr[0]] = stance[k]
        ctrl[model.actuator(name).id] = stance[k]
    spec.add_key(name="stand", qpos=qpos.tolist(), ctrl=ctrl.tolist())


def actuator_names() -> list[str]:
    """Joint/actuator names in gait order: leg by leg (``LEG_NAMES``), coxa, femur, tibia."""
    return [f"{joint}_{leg}" for leg in LEG_NAMES for joint in ("coxa", "femur", "tibia")]
