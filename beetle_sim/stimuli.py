"""Electrical stimuli the backpack or stimulator delivers, with the paper's defaults (2.3).

A stimulus is a value: where it goes (electrode sites on the body, named as in the MJCF), its
pulse train, and its parameters. Bad values raise ``ValueError`` naming the field, the value
and the allowed range.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from beetle_sim.validation import check_range


class Side(StrEnum):
    LEFT = "left"
    RIGHT = "right"


def turn_sign(side: Side | str) -> float:
    """+1 for a left (counter-clockwise) turn: the right antenna's stimulus turns the beetle to the
    left (3.1); -1 for the left antenna's."""
    return 1.0 if Side(side) is Side.RIGHT else -1.0


ANTENNA_FREQUENCY_RANGE_HZ = (10.0, 40.0)
"""The controller's adjustment range, over which turning is graded (2.3, Fig. 1E)."""


def _number(owner: str, name: str, value, low: float, high: float) -> float:
    return check_range(f"{owner}.{name}", value, low, high)


def _pulse_starts(frequency_hz: float, duration_s: float) -> np.ndarray:
    period = 1.0 / frequency_hz
    return np.arange(0.0, duration_s - 1e-12, period)


@dataclass(frozen=True)
class AntennaStimulus:
    """Monophasic pulse train into one antenna; the beetle turns to the opposite side (3.1).

    Defaults (2.3): 2.5 V, 2 ms pulses, a 400 ms train; the frequency (10-40 Hz) is set by the
    controller.
    """

    side: Side | str
    frequency_hz: float = 25.0
    voltage_v: float = 2.5
    pulse_width_s: float = 0.002
    duration_s: float = 0.4

    def __post_init__(self) -> None:
        if isinstance(self.side, bool) or self.side not in tuple(Side):
            raise ValueError(f"AntennaStimulus.side must be 'left' or 'right', got {self.side!r}")
        object.__setattr__(self, "side", Side(self.side))
        low, high = ANTENNA_FREQUENCY_RANGE_HZ
        object.__setattr__(
            self, "frequency_hz", _number("AntennaStimulus", "frequency_hz", self.frequency_hz, low, high)
        )
        object.__setattr__(self, "voltage_v", _number("AntennaStimulus", "voltage_v", self.voltage_v, 0.1, 5.0))
        object.__setattr__(self, "duration_s", _number("AntennaStimulus", "duration_s", self.duration_s, 0.01, 5.0))
        max_width = 0.5 / self.frequency_hz  # a pulse must end before the next begins
        object.__setattr__(
            self,
            "pulse_width_s",
            _number("AntennaStimulus", "pulse_width_s", self.pulse_width_s, 1e-5, max_width),
        )

    @property
    def kind(self) -> str:
        return "antenna"

    @property
    def turn_sign(self) -> float:
        """The sign of the turn this stimulus gives (``turn_sign``)."""
        return turn_sign(self.side)

    @property
    def electrode_sites(self) -> tuple[str, str]:
        """Working electrode in the antenna, common electrode in the pronotum (2.3, Fig. 1B)."""
        return (f"electrode_antenna_{self.side}", "electrode_pronotum")

    def pulse_times(self) -> np.ndarray:
        """Onsets of the pulses (s), relative to the train's start."""
        return _pulse_starts(self.frequency_hz, self.duration_s)


@dataclass(frozen=True)
class ElytraStimulus:
    """Both elytra at once: the beetle accelerates forward (3.1, Fig. 1F).

    Defaults (2.3): 2.5 V, 20 Hz, 200 ms, 50 % duty cycle. Graded responses with frequency
    exist (Nguyen et al. 2020) but were not used by the paper's controller.
    """

    frequency_hz: float = 20.0
    voltage_v: float = 2.5
    duration_s: float = 0.2
    duty_cycle: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "frequency_hz", _number("ElytraStimulus", "frequency_hz", self.frequency_hz, 1.0, 200.0)
        )
        object.__setattr__(self, "voltage_v", _number("ElytraStimulus", "voltage_v", self.voltage_v, 0.1, 5.0))
        object.__setattr__(self, "duration_s", _number("ElytraStimulus", "duration_s", self.duration_s, 0.01, 5.0))
        object.__setattr__(self, "duty_cycle", _number("ElytraStimulus", "duty_cycle", self.duty_cycle, 0.01, 0.99))

    @property
    def kind(self) -> str:
        return "elytra"

    @property
    def pulse_width_s(self) -> float:
        return self.duty_cycle / self.frequency_hz

    @property
    def electrode_sites(self) -> tuple[str, str, str]:
        """Both elytra's working electrodes and the common one in the pronotum (2.3)."""
        return ("electrode_elytron_left", "electrode_elytron_right", "electrode_pronotum")

    def pulse_times(self) -> np.ndarray:
        return _pulse_starts(self.frequency_hz, self.duration_s)


Stimulus = AntennaStimulus | ElytraStimulus
