"""rpcsym: rotorcraft-pilot coupling stability.

The runtime needs numpy, scipy and matplotlib only; the symbolic derivation lives in ``derive/`` and
its output in ``rpcsym.generated``.
"""
from .params import Params, bo105
from .rotorcraft import INPUTS, STATES, Rotorcraft

__version__ = "0.1.0"

__all__ = ["Params", "bo105", "Rotorcraft", "STATES", "INPUTS", "__version__"]
