"""Leg geometry in the thorax frame and its inverse kinematics, vectorised over time and legs.

The frame is the thorax body's: x forward, y left, z up, origin at the thorax centre. Joint
angle conventions match ``beetle_sim.body``: coxa protraction (+), femur levation (+), tibia
flexion (+), identical on both sides.
"""

from __future__ import annotations

import math

import numpy as np

from beetle_sim.anatomy import LEG_NAMES, Anatomy


def leg_frame_yaw(side: str, rest_azimuth_deg: float) -> float:
    """Yaw (rad) of a leg's local frame, whose x axis points along the coxa at rest."""
    psi = math.radians(rest_azimuth_deg)
    lateral = 1.0 if side == "L" else -1.0
    return math.atan2(lateral * math.cos(psi), math.sin(psi))


class LegKinematics:
    """Arrays of the six legs' geometry, in ``LEG_NAMES`` order."""

    def __init__(self, anatomy: Anatomy):
        self.anatomy = anatomy
        geos = [anatomy.legs[int(name[1]) - 1] for name in LEG_NAMES]
        self.mirror = np.array([1.0 if name[0] == "L" else -1.0 for name in LEG_NAMES])
        self.attach = np.array([g.attach_mm for g in geos]) * np.c_[np.ones(6), self.mirror, np.ones(6)]
        self.frame_yaw = np.array(
            [leg_frame_yaw(n[0], g.rest_azimuth_deg) for n, g in zip(LEG_NAMES, geos, strict=True)]
        )
        self.coxa = np.array([g.coxa_mm for g in geos])
        self.femur = np.array([g.femur_mm for g in geos])
        self.tibia = np.array([g.tibia_mm for g in geos])
        foot_z = -(anatomy.stand_height_mm - anatomy.foot_radius_mm)
        self.neutral_foot = np.array(
            [[g.foot_mm[0], m * g.foot_mm[1], foot_z] for g, m in zip(geos, self.mirror, strict=True)]
        )
        self.lower = np.radians(
            np.tile([anatomy.coxa_range_deg[0], anatomy.femur_range_deg[0], anatomy.tibia_range_deg[0]], 6)
        )
        self.upper = np.radians(
            np.tile([anatomy.coxa_range_deg[1], anatomy.femur_range_deg[1], anatomy.tibia_range_deg[1]], 6)
        )

    def inverse(self, feet_mm: np.ndarray) -> np.ndarray:
        """Joint angles (rad) that put each foot centre at ``feet_mm``.

        ``feet_mm`` is (..., 6, 3) in the thorax frame; returns (..., 18) ordered leg by leg as
        (coxa, femur, tibia), the actuator order of the model. Out-of-reach targets are clipped
        to the reachable annulus, and angles to the joint ranges.
        """
        d = feet_mm - self.attach
        azimuth = np.arctan2(d[..., 1], d[..., 0])
        coxa = self.mirror * _wrap(self.frame_yaw - azimuth)
        rho = np.hypot(d[..., 0], d[..., 1]) - self.coxa
        height = d[..., 2]
        lf, lt = self.femur, self.tibia
        reach = np.clip(np.hypot(rho, height), np.abs(lf - lt) + 1e-6, 0.999 * (lf + lt))
        cos_knee = np.clip((lf**2 + lt**2 - reach**2) / (2 * lf * lt), -1.0, 1.0)
        tibia = math.pi - np.arccos(cos_knee)
        femur = np.arctan2(height, rho) + np.arctan2(lt * np.sin(tibia), lf + lt * np.cos(tibia))
        angles = np.stack([coxa, femur, tibia], axis=-1).reshape(*feet_mm.shape[:-2], 18)
        return np.clip(angles, self.lower, self.upper)

    def forward(self, angles: np.ndarray) -> np.ndarray:
        """Foot centres (..., 6, 3) for joint angles (..., 18); the inverse of ``inverse``."""
        q = angles.reshape(*angles.shape[:-1], 6, 3)
        yaw = self.frame_yaw - self.mirror * q[..., 0]
        femur, tibia = q[..., 1], q[..., 1] - q[..., 2]
        radial = self.coxa + self.femur * np.cos(femur) + self.tibia * np.cos(tibia)
        z = self.femur * np.sin(femur) + self.tibia * np.sin(tibia)
        return self.attach + np.stack([radial * np.cos(yaw), radial * np.sin(yaw), z], axis=-1)


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi
