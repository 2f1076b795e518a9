"""The pitching-moment selection of a model's ``pitch_terms`` as a numeric weight, for the independent
numeric multiblade path of the tests (``derive.lag_study.numeric_blade_sum``: the per-blade loads of
``derive`` evaluated numerically and summed over the N_b blades at an arbitrary azimuth, where the symbolic
path averages over psi).
"""
from __future__ import annotations

from derive.residualize import TERM_SETS

_COORDS = ("b", "z", "ax", "ay")


def weight_function(terms: str):
    """``weight(part, index)`` of one entry of ``derive.residualize.TERM_SETS`` on the 12 per-blade states
    (index % 3: 0 displacement, 1 rate, 2 acceleration; index // 3: b, z, ax, ay)."""
    parts, orders, coords = TERM_SETS[terms]

    def weight(part: str, j: int) -> float:
        return float(part in parts and j % 3 in orders and (coords is None or _COORDS[j // 3] in coords))

    return weight
