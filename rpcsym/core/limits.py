"""The size policy: one documented ceiling for every input that sets work or memory.

The analyses (API) and the command line check their arguments against these ceilings *before* any work, and
refuse a value outside them with a one-line ``ValueError`` naming the field and the allowed range (the CLI prints
it and exits with status 2). The ceilings are generous for the physics (a pilot-vehicle loop has delays of a few
tenths of a second and its modes lie between about 0.01 and 100 Hz) and keep every call within seconds and
within a few hundred MB of memory (the largest peak measured at the ceilings, :data:`PEAK_MEMORY_MB`, is listed
in ``rpcsym --help``; the table is benchmarks/MEMORY.md).

=====================  ==========================================  ============================================
quantity               ceiling                                     why
=====================  ==========================================  ============================================
delay tau_Y            ``[0, DELAY_MAX_S]`` = [0, 5] s             pilot + simulator delays are < 1 s; the work
                                                                   of the delayed-loop methods grows with tau
loop gain G_Y          ``[0, GAIN_MAX]`` = [0, 1e6]                the maps span 0.1-100; beyond, the loop
                                                                   responses overflow
frequencies            ``[F_MIN_HZ, F_MAX_HZ]`` = [1e-4, 1e4] Hz   the modes lie in 0.01-100 Hz
frequency points       ``[2, FREQ_POINTS_MAX]`` = 200,000          memory of the maps ~ points x branches
delay points           ``DELAY_POINTS_MAX`` = 10,000               a table or a grid of delays
gain points            ``GAIN_POINTS_MAX`` = 10,000                a grid of gains
(delay, gain) points   ``GRID_POINTS_MAX`` = 4,000,000             root counts on a grid
map branch points      ``BRANCH_POINTS_MAX`` = 4,000,000            the drawn branches of a stability map:
                       (about tau_max x f_max branches x points)
roots listed           ``[1, ROOTS_MAX]`` = 500                    rightmost roots of the delayed loop
Chebyshev order        ``[2, ORDER_MAX]`` = 1000                   an (n + N)^2 eigenvalue problem
simulation steps       ``SIMULATION_STEPS_MAX`` = 2,000,000        one step per loop iteration
simulation length      ``(0, T_END_MAX_S]`` = 600 s
Monte-Carlo samples    ``[1, SAMPLES_MAX]`` = 10,000,000           chunk lists and result arrays in memory
Monte-Carlo chunk      ``[1, CHUNK_SIZE_MAX]`` = 100,000 and       memory of one chunk's maps
                       chunk x frequency points <= 20,000,000
=====================  ==========================================  ============================================

A delayed-loop root computation whose discretisation would need a Chebyshev order above :data:`ORDER_MAX`
(a delay or a pole far beyond a helicopter loop's) is refused, never answered with a partial root set.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = [
    "DELAY_MAX_S", "GAIN_MAX", "F_MIN_HZ", "F_MAX_HZ", "FREQ_POINTS_MAX", "DELAY_POINTS_MAX", "GAIN_POINTS_MAX",
    "ROOTS_MAX", "ORDER_MAX", "GRID_POINTS_MAX", "BRANCH_POINTS_MAX", "check_branch_points", "SIMULATION_STEPS_MAX",
    "T_END_MAX_S", "SAMPLES_MAX", "CHUNK_SIZE_MAX", "PEAK_MEMORY_MB",
    "CHUNK_WORK_MAX", "check_real", "check_delay", "check_delays", "check_gain", "check_frequency",
    "check_frequency_range", "check_count", "check_angular_frequencies", "help_text",
]

DELAY_MAX_S: float = 5.0
GAIN_MAX: float = 1e6
F_MIN_HZ: float = 1e-4
F_MAX_HZ: float = 1e4
FREQ_POINTS_MAX: int = 200_000
DELAY_POINTS_MAX: int = 10_000
GAIN_POINTS_MAX: int = 10_000
ROOTS_MAX: int = 500
ORDER_MAX: int = 1000
SIMULATION_STEPS_MAX: int = 2_000_000
T_END_MAX_S: float = 600.0
SAMPLES_MAX: int = 10_000_000
CHUNK_SIZE_MAX: int = 100_000
#: Largest number of points of a (delay, gain) grid (root counts).
GRID_POINTS_MAX: int = 4_000_000
#: Largest number of points of all the branches of a drawn stability map (branches ~ tau_max x f_max, each one
#: sampled at every frequency point).
BRANCH_POINTS_MAX: int = 4_000_000
#: Largest peak memory (MB, resident) measured for a request at these ceilings (benchmarks/MEMORY.md).
PEAK_MEMORY_MB: int = 362
#: Largest ``chunk_size x n_freq`` of a Monte-Carlo chunk.
CHUNK_WORK_MAX: int = 20_000_000


def _real(field: str, value, allowed: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{field}: value {value!r} is not a number; allowed range {allowed}")
    try:
        return float(value)
    except (OverflowError, TypeError, ValueError):
        raise ValueError(f"{field}: value {value!r} outside the allowed range {allowed}") from None


def check_real(field: str, value, lower: float, upper: float, unit: str = "-", lower_open: bool = False) -> float:
    """``value`` as a float in ``[lower, upper]`` (``(lower, upper]`` with ``lower_open``), else ``ValueError``."""
    allowed = f"{'(' if lower_open else '['}{lower:g}, {upper:g}] ({unit})"
    x = _real(field, value, allowed)
    if not (math.isfinite(x) and (x > lower if lower_open else x >= lower) and x <= upper):
        raise ValueError(f"{field}: value {x!r} outside the allowed range {allowed}")
    return x


def check_delay(field: str, value) -> float:
    """A delay in ``[0, DELAY_MAX_S]`` (s)."""
    return check_real(field, value, 0.0, DELAY_MAX_S, "s")


def check_delays(field: str, values) -> np.ndarray:
    """An array (shape kept) of at most :data:`DELAY_POINTS_MAX` delays, each in ``[0, DELAY_MAX_S]`` (s)."""
    d = np.asarray(values)
    if d.dtype == object or np.iscomplexobj(d) or not (np.issubdtype(d.dtype, np.number)) or d.dtype == np.bool_:
        raise ValueError(f"{field}: delays must be real numbers in [0, {DELAY_MAX_S:g}] (s)")
    d = d.astype(float)
    if d.size > DELAY_POINTS_MAX:
        raise ValueError(f"{field}: {d.size} delays; the allowed maximum is {DELAY_POINTS_MAX}")
    if not np.all(np.isfinite(d)) or np.any(d < 0) or np.any(d > DELAY_MAX_S):
        bad = d.reshape(-1)[~(np.isfinite(d) & (d >= 0) & (d <= DELAY_MAX_S)).reshape(-1)][0]
        raise ValueError(f"{field}: value {float(bad)!r} outside the allowed range [0, {DELAY_MAX_S:g}] (s)")
    return d


def check_gain(field: str, value, positive: bool = False) -> float:
    """A loop gain in ``[0, GAIN_MAX]`` (``(0, GAIN_MAX]`` with ``positive``)."""
    return check_real(field, value, 0.0, GAIN_MAX, "-", lower_open=positive)


def check_frequency(field: str, value) -> float:
    """A frequency in ``[F_MIN_HZ, F_MAX_HZ]`` (Hz)."""
    return check_real(field, value, F_MIN_HZ, F_MAX_HZ, "Hz")


def check_angular_frequencies(field: str, values) -> np.ndarray:
    """A 0-D or 1-D array of at most :data:`FREQ_POINTS_MAX` real angular frequencies (rad/s), each in
    ``[2 pi F_MIN_HZ, 2 pi F_MAX_HZ]`` (the frequencies of the command line, in rad/s)."""
    lo, hi = 2 * math.pi * F_MIN_HZ, 2 * math.pi * F_MAX_HZ
    allowed = f"[{lo:.6g}, {hi:.6g}] (rad/s)"
    w = np.asarray(values) if not isinstance(values, (str, bytes)) else np.asarray(None)
    if w.dtype == object or w.dtype == np.bool_ or np.iscomplexobj(w) or not np.issubdtype(w.dtype, np.number):
        raise ValueError(f"{field}: frequencies must be real numbers in {allowed}")
    if w.ndim > 1:
        raise ValueError(f"{field}: frequencies must be one value or a 1-D array, got shape {w.shape}")
    w = w.astype(float)
    if w.size > FREQ_POINTS_MAX:
        raise ValueError(f"{field}: {w.size} frequencies; the allowed maximum is {FREQ_POINTS_MAX}")
    ok = np.isfinite(w) & (w >= lo) & (w <= hi)
    if not np.all(ok):
        raise ValueError(f"{field}: value {float(w.reshape(-1)[~ok.reshape(-1)][0])!r} outside the allowed range "
                         f"{allowed}")
    return w


def check_count(field: str, value, minimum: int, maximum: int) -> int:
    """A whole number in ``[minimum, maximum]`` (a float with an integral value is accepted)."""
    allowed = f"[{minimum}, {maximum}] (a whole number)"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{field}: value {value!r} is not a whole number; allowed range {allowed}")
    try:
        if isinstance(value, numbers.Integral):
            n = int(value)
        else:
            x = float(value)
            if not (math.isfinite(x) and x == round(x)):
                raise ValueError
            n = int(x)
    except (OverflowError, ValueError):
        raise ValueError(f"{field}: value {value!r} is not a whole number; allowed range {allowed}") from None
    if not minimum <= n <= maximum:
        raise ValueError(f"{field}: value {n!r} outside the allowed range {allowed}")
    return n


def check_frequency_range(f_min_hz, f_max_hz, n, fields: tuple[str, str, str] = ("f_min_hz", "f_max_hz", "n"),
                          n_min: int = 2) -> tuple[float, float, int]:
    """``(f_min, f_max, n)`` checked: both in ``[F_MIN_HZ, F_MAX_HZ]``, ``f_max > f_min``, ``n`` in
    ``[n_min, FREQ_POINTS_MAX]``."""
    lo = check_frequency(fields[0], f_min_hz)
    hi = check_frequency(fields[1], f_max_hz)
    if not hi > lo:
        raise ValueError(f"{fields[1]}: value {hi!r} must exceed {fields[0]} = {lo!r} (empty frequency range)")
    return lo, hi, check_count(fields[2], n, n_min, FREQ_POINTS_MAX)


def check_branch_points(field: str, n_branches: int, n_points: int) -> None:
    """Refuse drawing more than :data:`BRANCH_POINTS_MAX` branch points (``n_branches x n_points``)."""
    if n_branches * n_points > BRANCH_POINTS_MAX:
        raise ValueError(f"{field}: {n_branches} branches x {n_points} frequencies to draw; the allowed maximum is "
                         f"{BRANCH_POINTS_MAX} points (a smaller delay range, highest frequency or number of points)")


def help_text() -> str:
    """The ceilings in one paragraph (for the CLI help)."""
    return (f"Ceilings (refused with one line, exit 2, before any work): delays 0-{DELAY_MAX_S:g} s, gains "
            f"0-{GAIN_MAX:g}, frequencies {F_MIN_HZ:g}-{F_MAX_HZ:g} Hz with at most {FREQ_POINTS_MAX} points, "
            f"at most {DELAY_POINTS_MAX} delays, {ROOTS_MAX} roots, Chebyshev order {ORDER_MAX}, "
            f"{BRANCH_POINTS_MAX} drawn map-branch points (about tau_max x f_max x n), "
            f"{SIMULATION_STEPS_MAX} simulation steps over at most {T_END_MAX_S:g} s, {SAMPLES_MAX} Monte-Carlo "
            f"samples in chunks of at most {CHUNK_SIZE_MAX} (see rpcsym.core.limits). Peak memory measured at "
            f"these ceilings: {PEAK_MEMORY_MB} MB (benchmarks/MEMORY.md).")
