"""How clearly a rotor mode shows in ``|H_YC|``: its peak over the background, in dB (docs/model.md sec. 17).

The measure of the lag-body coupling study: the largest ``|H_YC|`` within ``f_mode +/- half_width_hz`` over
the geometric mean of ``|H_YC|`` at ``f_mode -/+ background_offset_hz``. A mode that does not reach the
seat output (weak coupling, heavy damping) gives about 0 dB; a clear resonance 6 dB or more.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rpcsym.core.checks import positive_finite

__all__ = ["ModePeak", "mode_peak"]


@dataclass(frozen=True)
class ModePeak:
    """A mode's peak in ``|H_YC|``.

    Attributes
    ----------
    mode : str
        The mode's label (the paper's name, e.g. ``"lag_regressive"``).
    mode_freq_hz, mode_damping : float
        The mode's frequency (Hz) and damping ratio.
    peak_freq_hz : float
        Frequency of the largest ``|H_YC|`` near the mode (Hz).
    peak_db : float
        That maximum over the background (dB).
    """

    mode: str
    mode_freq_hz: float
    mode_damping: float
    peak_freq_hz: float
    peak_db: float

    def to_dict(self) -> dict:
        return {"mode": self.mode, "mode_freq_hz": self.mode_freq_hz, "mode_damping": self.mode_damping,
                "peak_freq_hz": self.peak_freq_hz, "peak_db": self.peak_db}


def mode_peak(vehicle, mode: str = "lag_regressive", half_width_hz: float = 0.25,
              background_offset_hz: float = 0.5, n: int = 2001) -> ModePeak:
    """The peak of ``mode`` in ``|H_YC|`` of ``vehicle`` over its background (module docstring).

    Parameters
    ----------
    vehicle : rpcsym.Rotorcraft
    mode : str
        The paper's label of the mode (``vehicle.modes().by_label``).
    half_width_hz, background_offset_hz : float
        Search half-width around the mode frequency, and the offset of the two background points (Hz);
        the offset must exceed the half-width.
    n : int
        Frequencies searched.

    Raises
    ------
    ValueError
        Non-positive widths, an offset not above the half-width, or background points at or below 0 Hz.
    KeyError
        No mode carries the label.
    """
    from rpcsym.model.transfer import vehicle_response

    half_width_hz = positive_finite("half_width_hz", half_width_hz, "Hz")
    background_offset_hz = positive_finite("background_offset_hz", background_offset_hz, "Hz")
    if background_offset_hz <= half_width_hz:
        raise ValueError(f"background_offset_hz ({background_offset_hz}) must exceed half_width_hz ({half_width_hz})")
    m = vehicle.modes().by_label(mode)
    f0 = float(m.freq_hz)
    if f0 - background_offset_hz <= 0:
        raise ValueError(f"the {mode} mode at {f0:.3g} Hz is too slow for a background {background_offset_hz} Hz below it")
    f = np.linspace(f0 - half_width_hz, f0 + half_width_hz, int(n))
    h = np.abs(vehicle_response(vehicle, 2j * np.pi * f)[0])
    hb = np.abs(vehicle_response(vehicle, 2j * np.pi * np.array([f0 - background_offset_hz,
                                                                  f0 + background_offset_hz]))[0])
    k = int(np.argmax(h))
    return ModePeak(mode, f0, float(m.damping), float(f[k]), float(20 * math.log10(h[k] / math.sqrt(hb[0] * hb[1]))))
