"""Anatomical and physical parameters of the simulated *Zophobas morio* beetle.

Units throughout the body model: length mm, mass g, time s; so force is µN (g·mm/s²) and
torque µN·mm. The floor coordinates of the task share the millimetre, which keeps positions
readable without conversion.

Every number cites its source. "Assumption" marks a value the paper and the collected
literature (``assets/README.md``) do not give; those are exposed here so they can be varied.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from beetle_sim.validation import check_positive as _check_positive
from beetle_sim.validation import check_range as _check_range

LEG_NAMES: tuple[str, ...] = ("L1", "L2", "L3", "R1", "R2", "R3")
"""Leg order used everywhere: left then right; 1 = pro-, 2 = meso-, 3 = metathoracic."""


class Payload(StrEnum):
    """What the beetle carries on its elytra."""

    NONE = "none"
    MARKERS = "markers"  # the navigation runs' carbon frame with 3 reflective markers (2.4)
    BACKPACK = "backpack"  # the wireless stimulator and battery of 2.2


@dataclass(frozen=True)
class LegGeometry:
    """One thoracic segment's leg pair (mirrored left/right), lengths in mm, angles in degrees."""

    coxa_mm: float
    femur_mm: float
    tibia_mm: float
    """Tibia with the tarsus, which is modelled as part of it (rigid, ending in the foot)."""
    attach_mm: tuple[float, float, float]
    """Coxa joint of the left leg in the thorax frame (x forward, y left, z up); right is mirrored."""
    rest_azimuth_deg: float
    """Direction of the coxa at zero protraction, from lateral towards forward (+) or back (-)."""
    foot_mm: tuple[float, float]
    """Neutral foot position (x, y) of the left leg in the thorax frame; right is mirrored."""

    def __post_init__(self) -> None:
        for name in ("coxa_mm", "femur_mm", "tibia_mm"):
            _check_positive(f"LegGeometry.{name}", getattr(self, name))
        _check_range("LegGeometry.rest_azimuth_deg", self.rest_azimuth_deg, -90.0, 90.0)


def _default_legs() -> tuple[LegGeometry, LegGeometry, LegGeometry]:
    # Assumption: no Z. morio leg measurements exist (protocol.md "Open"; literature.md "Not
    # found"). Lengths are proportioned for a 25 mm body with the hind legs longest, as in
    # tenebrionids; the tarsus (5-5-4 segments, literature.md) is folded into the tibia.
    # Attachment points sit on the ventral thorax near the midline, as in beetles.
    return (
        LegGeometry(1.2, 5.0, 5.5, (5.0, 1.8, -1.5), 30.0, (9.0, 9.5)),
        LegGeometry(1.4, 5.0, 5.5, (1.5, 2.2, -1.8), -3.0, (1.0, 12.5)),
        LegGeometry(1.6, 6.0, 7.0, (-1.2, 2.6, -1.8), -37.0, (-7.5, 11.0)),
    )


@dataclass(frozen=True)
class Anatomy:
    """The beetle's body plan; ``beetle_sim.body.build_spec`` turns it into an MjSpec."""

    body_mass_g: float = 0.5
    """Beetle without payload; paper 2.1: ~0.4-0.6 g."""
    payload: Payload = Payload.MARKERS
    """Default: the marker frame of the navigation experiments (2.4, Fig. S1B)."""

    # Segment half-sizes of the ellipsoids (x, y, z) in mm and their centres on the midline.
    # Sum of the extents gives ~25 mm body length (paper 2.1: ~2-2.5 cm) and ~8 mm height
    # (literature.md, species pages). Individual proportions are assumptions.
    head_half_mm: tuple[float, float, float] = (2.0, 2.2, 1.6)
    head_x_mm: float = 10.5
    pronotum_half_mm: tuple[float, float, float] = (2.6, 3.4, 2.0)
    pronotum_x_mm: float = 5.5
    thorax_half_mm: tuple[float, float, float] = (2.5, 3.4, 2.2)
    abdomen_half_mm: tuple[float, float, float] = (6.0, 3.6, 2.2)
    abdomen_x_mm: float = -6.0
    elytra_half_mm: tuple[float, float, float] = (8.2, 4.0, 2.8)
    elytra_center_mm: tuple[float, float] = (-4.0, 0.8)
    antenna_length_mm: float = 4.0
    """Antennae after the flagellum was trimmed for the electrode (2.3); assumption."""

    # Mass fractions of body_mass_g; assumption: no segment masses are published for Z. morio.
    mass_fraction: dict[str, float] = field(
        default_factory=lambda: {
            "head": 0.10,
            "pronotum": 0.14,
            "thorax": 0.20,
            "abdomen": 0.28,
            "elytra": 0.10,
            "antennae": 0.01,
            "legs": 0.17,
        }
    )

    legs: tuple[LegGeometry, LegGeometry, LegGeometry] = field(default_factory=_default_legs)
    """Pro-, meso- and metathoracic leg pairs."""
    foot_radius_mm: float = 0.35
    """Tarsal pad contact sphere; assumption sized to a ~0.7 mm tarsus."""
    stand_height_mm: float = 4.0
    """Thorax centre above the floor in the neutral stance; gives ~1.8 mm ventral clearance."""

    # Joint ranges in degrees. Assumption for Z. morio (no data): wide enough to bracket the
    # excursions of walking cockroach legs (Bender et al. 2010, PLoS ONE, 3D leg kinematics).
    coxa_range_deg: tuple[float, float] = (-60.0, 60.0)
    """Protraction (+) / retraction (-) about the vertical, from the rest azimuth."""
    femur_range_deg: tuple[float, float] = (-40.0, 90.0)
    """Levation (+) / depression (-) of the femur from horizontal."""
    tibia_range_deg: tuple[float, float] = (0.0, 160.0)
    """Flexion of the tibia below the femur's line."""

    def __post_init__(self) -> None:
        _check_range("Anatomy.body_mass_g", self.body_mass_g, 0.05, 5.0)
        Payload(self.payload)
        for name in (
            "head_half_mm",
            "pronotum_half_mm",
            "thorax_half_mm",
            "abdomen_half_mm",
            "elytra_half_mm",
        ):
            for axis, value in zip("xyz", getattr(self, name), strict=True):
                _check_positive(f"Anatomy.{name}[{axis}]", value)
        for name in ("antenna_length_mm", "foot_radius_mm", "stand_height_mm"):
            _check_positive(f"Anatomy.{name}", getattr(self, name))
        expected = {"head", "pronotum", "thorax", "abdomen", "elytra", "antennae", "legs"}
        if set(self.mass_fraction) != expected:
            raise ValueError(
                f"Anatomy.mass_fraction must have keys {sorted(expected)}, got {sorted(self.mass_fraction)}"
            )
        for key, value in self.mass_fraction.items():
            _check_range(f"Anatomy.mass_fraction[{key!r}]", value, 1e-6, 1.0)
        total = sum(self.mass_fraction.values())
        if abs(total - 1.0) > 1e-6:
            raise ValueError(f"Anatomy.mass_fraction must sum to 1, got {total:.6f}")
        if len(self.legs) != 3:
            raise ValueError(f"Anatomy.legs must hold 3 leg pairs, got {len(self.legs)}")
        for name in ("coxa_range_deg", "femur_range_deg", "tibia_range_deg"):
            low, high = getattr(self, name)
            if not low < high:
                raise ValueError(f"Anatomy.{name} must be (low, high) with low < high, got {low, high}")

    @property
    def payload_mass_g(self) -> float:
        return PAYLOAD_MASS_G[Payload(self.payload)]

    @property
    def total_mass_g(self) -> float:
        return self.body_mass_g + self.payload_mass_g


PAYLOAD_MASS_G: dict[Payload, float] = {
    Payload.NONE: 0.0,
    Payload.MARKERS: 0.020,  # carbon frame with 3 markers, "~20 mg" (2.4)
    Payload.BACKPACK: 0.45,  # backpack ~0.25 g + battery ~0.2 g (2.2, Fig. 1A)
}
