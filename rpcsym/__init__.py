"""rpcsym: rotorcraft-pilot coupling stability.

The runtime needs numpy, scipy and matplotlib only; the symbolic derivation lives in ``derive/`` and
its output in ``rpcsym.generated``.

Main entry points: :class:`Params` / :func:`bo105` (data), :class:`Rotorcraft` (the 6-DOF model,
``.modes()``, ``.state_space()``), :func:`pilot`, :func:`loop`, :func:`stability_map`,
:func:`bode_response`, :func:`nyquist_response`, :mod:`rpcsym.trim` (``rpcsym.trim(params)`` or
:func:`apply_trim`), :mod:`rpcsym.studies`, :mod:`rpcsym.calibrate`.
"""
from . import gradient, trim
from .analysis import *  # noqa: F401,F403
from .analysis import __all__ as _analysis_all
from .batch import BatchLoop, BatchMap, batch_modes, critical_gains
from .delay_roots import DelayRoots, rightmost_roots
from .gradient import Gradient
from .montecarlo import MonteCarloResult, run_montecarlo
from .root_count import count_map, unstable_count
from .simulate import SimulationResult, simulate
from .params import Params, bo105
from .rotorcraft import INPUTS, STATES, Rotorcraft
from .trim import TrimResult, apply_trim

__version__ = "0.1.0"

__all__ = ["Params", "bo105", "Rotorcraft", "STATES", "INPUTS", "trim", "TrimResult", "apply_trim",
           "gradient", "Gradient", "critical_gains", "batch_modes", "BatchLoop", "BatchMap", "run_montecarlo",
           "MonteCarloResult", "rightmost_roots", "DelayRoots", "unstable_count", "count_map", "simulate", "SimulationResult",
           "__version__", *_analysis_all]
