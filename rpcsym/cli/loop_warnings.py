"""The one warning line of a loop that is unstable before any pilot gain is applied (open loop), or at the
nominal pilot gain G_Y = 1 for some delay (the lowest point of its map below 1)."""
from __future__ import annotations

import sys

__all__ = ["open_loop_warning", "nominal_gain_warning", "warn_open_loop", "warn_map"]


def open_loop_warning(n_rhp: int) -> str | None:
    """The line for ``n_rhp`` open-loop poles in the right half-plane (``None`` for 0)."""
    if not n_rhp:
        return None
    return (f"warning: the open loop has {n_rhp} pole(s) in the right half-plane: the closed loop is unstable "
            f"below G_crit too (G_crit is only the first crossing of the boundary)")


def nominal_gain_warning(min_gain: float, delay_s: float) -> str | None:
    """The line for a map whose lowest point lies below the nominal gain ``G_Y = 1`` (``None`` otherwise)."""
    if not min_gain < 1.0:
        return None
    return (f"warning: the nominal loop (G_Y = 1) is unstable: the lowest point of the map is G_Y = {min_gain:.4g} "
            f"< 1 (at tau_Y = {1e3 * delay_s:.4g} ms)")


def _emit(command: str, line: str | None, file=None) -> bool:
    if line is None:
        return False
    (file or sys.stderr).write(f"rpcsym {command}: {line}\n")
    return True


def warn_open_loop(command: str, loop, file=None) -> bool:
    """Write the open-loop line of ``loop`` (its ``unstable_poles()``) on stderr; ``True`` if written."""
    import numpy as np

    fn = getattr(loop, "unstable_poles", None)
    n = int(np.size(fn())) if callable(fn) else 0
    return _emit(command, open_loop_warning(n), file)


def warn_map(command: str, smap, file=None) -> list[str]:
    """The line of a :class:`rpcsym.analysis.stability.StabilityMap`: open loop unstable, else lowest point of
    the whole map below ``G_Y = 1`` (at most one line). Returns the lines written."""
    line = open_loop_warning(smap.open_loop_unstable)  # it implies the other: one line
    if line is None:
        low = smap.min_gain()
        line = nominal_gain_warning(low.gain, low.delay_s)
    return [line] if _emit(command, line, file) else []
