"""Loop analysis API: transfer functions, pilots, the pilot-vehicle loop, stability maps, Bode/Nyquist.

The lead re-exports everything here from :mod:`rpcsym` (``from .analysis import *``).
"""
from .freqresp import BodeResponse, NyquistResponse, bode_response, frequency_grid, nyquist_response, refine_frequencies
from .loop import Loop, loop
from .pilot import G_ACCEL, PILOTS, Pilot, pilot
from .stability import CriticalGain, MapPoint, StabilityMap, stability_map
from .transfer import StateSpaceResponse, vehicle_response

__all__ = [
    "StateSpaceResponse", "vehicle_response",
    "Pilot", "pilot", "PILOTS", "G_ACCEL",
    "Loop", "loop",
    "StabilityMap", "MapPoint", "CriticalGain", "stability_map",
    "BodeResponse", "NyquistResponse", "bode_response", "nyquist_response", "frequency_grid", "refine_frequencies",
]
