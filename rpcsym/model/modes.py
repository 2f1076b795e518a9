"""Named eigenmodes of the 6-DOF air-resonance model and mode tracking through parameter sweeps.

Every one of the 12 eigenvalues of the first-order system (state ``x = [q, dq/dt]`` in seconds) is
listed: one :class:`Mode` per complex-conjugate pair (the member with ``Im(lambda) > 0``) and one per
real root, including the two numerically zero attitude roots. The modes are named from their modal
content, never by sorting eigenvalues.

Naming rule
-----------
1. *Kind.* A root with ``|lambda| <= zero_tol`` is a **zero** root; otherwise a root with
   ``|Im lambda| <= 1e-9 |lambda|`` is **real**; the rest are **oscillatory** (complex pairs).
   The eigenvectors of a cluster of zero roots span a subspace in which LAPACK picks an arbitrary
   basis; the basis is rotated so that each vector is the projection of one degree of freedom (the
   best-contained first), so that a free airframe gives pure roll and pure pitch attitude vectors.
2. *Names.* :mod:`rpcsym.core.mode_naming` (the one naming rule, shared with
   :func:`rpcsym.analysis.batch.batch_modes`): energy-weighted participation of every coordinate
   (``|diag M|`` weights), group shares (flap, lag, roll, pitch, inflow, translation), whirl of each cyclic
   pair, and two names per mode: ``name`` (a reference name only where its group is the mode's largest
   content, else ``<largest group>_<kind>``) and ``label`` (the paper's name of the root in Tables 2/3,
   assigned without the content condition). For the nominal BO105 the two differ for two roots
   (``docs/model.md``, "Mode names": the paper's ``roll_subsidence`` is pitch and longitudinal flap, its
   ``flap_regressive`` the coupled roll / lateral-flap oscillation).

Frequency and damping: ``freq_hz = |Im lambda| / (2 pi)`` (0 for real and zero roots),
``damping = -Re lambda / |lambda|`` (1 for a real negative root, -1 for a real positive one). A zero
root neither decays nor grows: its damping is *defined* as 0 and its frequency as 0 (callers looking
for the least damped mode should skip ``kind == "zero"``).

Order: a :class:`ModeSet` iterates in the order of :data:`MODE_NAMES` (the order of the paper's
Tables 2 and 3, then the two attitude roots; a mode whose name is not a reference name but whose paper
label is sits in its label's row), followed by the other modes by increasing ``|lambda|``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

from rpcsym.core.outputs import open_atomic
from rpcsym.core.statespace import first_order

from rpcsym.core.mode_naming import (KIND_NAMES, OSCILLATORY, REAL, REFERENCE_NAMES, ZERO, coordinate_groups,
                                     name_modes)

__all__ = [
    "MODE_NAMES", "Mode", "ModeSet", "ModeTracks", "compute_modes", "modes_from_matrices",
    "modes_from_state_matrix", "mac", "track_modes",
]

#: Degrees of freedom (order of the rows of M, C, K; same as :data:`rpcsym.model.rotorcraft.STATES`).
DOFS: tuple[str, ...] = ("beta_1c", "beta_1s", "zeta_1c", "zeta_1s", "alpha_x", "alpha_y")

#: The reference mode names, in the documented iteration order of a :class:`ModeSet`.
MODE_NAMES: tuple[str, ...] = REFERENCE_NAMES
#: Cyclic coordinates of the built-in models (they enter only through their rates).
CYCLIC: tuple[str, ...] = ("alpha_x", "alpha_y")

@dataclass(frozen=True, eq=False)
class Mode:
    """One eigenvalue (or complex-conjugate pair) of the vehicle.

    Attributes
    ----------
    name : str
        Physical name (see the module docstring for the rule).
    eigenvalue : complex
        Eigenvalue in rad/s; for a pair the member with ``Im >= 0``.
    freq_hz : float
        ``|Im lambda| / (2 pi)`` in Hz; 0 for real and zero roots.
    damping : float
        Damping ratio ``-Re lambda / |lambda|`` (1 for a real negative root); 0 by definition for a
        zero root.
    eigenvector : ndarray, shape (2n,)
        Right eigenvector of the state matrix in seconds, ``[q (rad), dq/dt (rad/s)]``, scaled so that
        the energy-weighted norm of ``q`` is 1 and its largest weighted component is real positive.
        Read-only.
    participation : dict
        Energy-weighted share of each coordinate (keys: the model's states, :data:`DOFS` for the
        built-in models), summing to 1.
    kind : str
        ``"oscillatory"``, ``"real"`` or ``"zero"``.
    whirl : dict
        For each cyclic pair (``"flap"``, ``"lag"``, ...): the fraction of the cyclic motion whirling with
        the rotor (1 forward, 0 backward, 0.5 for a standing/real motion).
    label : str
        The paper's name of this root (Tables 2 and 3; ``""`` if none): equal to ``name`` unless the
        paper's name does not say the mode's largest content (see the module docstring).
    content : dict
        Share of each group (``flap``, ``lag``, ``roll``, ``pitch``, and any inflow or translation group;
        plus ``body`` = roll + pitch, ``rotor`` = flap + lag).
    """

    name: str
    eigenvalue: complex
    freq_hz: float
    damping: float
    eigenvector: np.ndarray = field(repr=False)
    participation: dict = field(repr=False)
    kind: str = "oscillatory"
    whirl: dict = field(default_factory=dict, repr=False)
    label: str = ""
    content: dict = field(default_factory=dict, repr=False)

    @property
    def real(self) -> float:
        """Real part of the eigenvalue (rad/s)."""
        return float(self.eigenvalue.real)

    @property
    def imag(self) -> float:
        """Imaginary part of the eigenvalue (rad/s), >= 0."""
        return float(self.eigenvalue.imag)

    @property
    def q(self) -> np.ndarray:
        """Displacement part of the eigenvector (one entry per coordinate, order of :attr:`participation`)."""
        return self.eigenvector[: len(self.participation)]

    def share(self, group: str) -> float:
        """Participation of a group (``flap``, ``lag``, ``roll``, ``pitch``, ``body``, ``rotor``, any other
        group of :attr:`content`) or of one coordinate; 0 for the body and rotor groups a model lacks."""
        if group in self.content:
            return float(self.content[group])
        if group in self.participation:
            return float(self.participation[group])
        if group in ("flap", "lag", "roll", "pitch"):
            return 0.0
        raise ValueError(f"unknown group {group!r}; allowed: {', '.join(list(self.content) + list(self.participation))}")

    @property
    def largest(self) -> str:
        """The group with the largest share (``body`` and ``rotor`` sums excluded)."""
        groups = {g: v for g, v in self.content.items() if g not in ("body", "rotor")}
        return max(groups, key=groups.get)

    def to_dict(self, detail: bool = False) -> dict[str, Any]:
        """Plain-``dict`` form for JSON.

        Keys ``name, label`` (the paper's label or ``None``), ``kind, real, imag`` (rad/s), ``freq_hz``,
        ``damping_ratio`` (-), ``damping_percent`` (% of critical), ``content`` (group shares, without the
        ``body``/``rotor`` sums) and ``participation`` (energy share of each coordinate, summing to 1); with
        ``detail`` also ``whirl``.
        """
        d: dict[str, Any] = {"name": self.name, "label": self.label or None, "kind": self.kind, "real": self.real,
                             "imag": self.imag, "freq_hz": float(self.freq_hz), "damping_ratio": float(self.damping),
                             "damping_percent": 100.0 * float(self.damping),
                             "content": {g: float(v) for g, v in self.content.items() if g not in ("body", "rotor")},
                             "participation": {k: float(v) for k, v in self.participation.items()}}
        if detail:
            d["whirl"] = {k: float(v) for k, v in self.whirl.items()}
        return d


def _order_key(mode: Mode) -> tuple:
    if mode.name in MODE_NAMES:
        return (0, MODE_NAMES.index(mode.name), 0.0, mode.name)
    if mode.label in MODE_NAMES:  # a root the paper names otherwise: in the paper's row
        return (0, MODE_NAMES.index(mode.label), 1.0, mode.name)
    return (1, 0, abs(mode.eigenvalue), mode.name)


class ModeSet(Sequence[Mode]):
    """All modes of one vehicle, in the documented order (:data:`MODE_NAMES`, then left-overs).

    Parameters
    ----------
    modes : iterable of Mode
        Names must be unique.
    omega : float
        Rotor speed (rad/s) of the vehicle, used by :func:`track_modes`.
    weights : array_like, shape (n,)
        The energy weights (``|diag M|``, one per coordinate) used for participation and for the MAC.

    Examples
    --------
    >>> import rpcsym
    >>> ms = rpcsym.Rotorcraft().modes()
    >>> ms.by_name("lag_regressive").freq_hz  # doctest: +SKIP
    2.22
    """

    def __init__(self, modes: Iterable[Mode], omega: float, weights: Sequence[float]):
        ms = sorted(modes, key=_order_key)
        names = [m.name for m in ms]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"mode names must be unique; repeated: {', '.join(dup)}")
        self._modes: tuple[Mode, ...] = tuple(ms)
        self._by_name = {m.name: m for m in ms}
        self.omega = float(omega)
        self.weights = np.asarray(weights, dtype=float).copy()
        self.weights.setflags(write=False)

    # Sequence protocol
    def __getitem__(self, i):
        if isinstance(i, str):
            return self.by_name(i)
        if isinstance(i, slice):
            return list(self._modes[i])
        return self._modes[i]

    def __len__(self) -> int:
        return len(self._modes)

    def __iter__(self) -> Iterator[Mode]:
        return iter(self._modes)

    def __contains__(self, item) -> bool:
        if isinstance(item, str):
            return item in self._by_name
        return item in self._modes

    def __repr__(self) -> str:
        inner = ", ".join(f"{m.name}={m.eigenvalue:.4g}" for m in self._modes)
        return f"ModeSet({inner})"

    # API
    @property
    def names(self) -> tuple[str, ...]:
        """Mode names in iteration order."""
        return tuple(m.name for m in self._modes)

    @property
    def eigenvalues(self) -> np.ndarray:
        """Every one of the state-space eigenvalues (rad/s), both members of each pair, in mode order."""
        out = []
        for m in self._modes:
            out.append(m.eigenvalue)
            if m.kind == "oscillatory":
                out.append(np.conj(m.eigenvalue))
        return np.array(out, dtype=complex)

    def by_name(self, name: str) -> Mode:
        """The mode called ``name``.

        Raises
        ------
        KeyError
            No such mode; the message lists the names present.
        """
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"no mode {name!r}; modes: {', '.join(self.names)}") from None

    def get(self, name: str, default=None):
        """The mode called ``name``, or ``default``."""
        return self._by_name.get(name, default)

    def renamed(self, mapping: Mapping[str, str]) -> "ModeSet":
        """A copy with some modes renamed (``{old: new}``); names must stay unique."""
        for old in mapping:
            if old not in self._by_name:
                raise KeyError(f"no mode {old!r}; modes: {', '.join(self.names)}")
        return ModeSet([replace(m, name=mapping.get(m.name, m.name)) for m in self._modes],
                       self.omega, self.weights)

    def to_dict(self, detail: bool = False) -> dict[str, Any]:
        """``{"modes": [Mode.to_dict(), ...]}`` in iteration order (see :meth:`Mode.to_dict`)."""
        return {"modes": [m.to_dict(detail) for m in self._modes]}

    def to_json(self, path, detail: bool = True) -> None:
        """Write :meth:`to_dict` as JSON (with the whirl fractions by default)."""
        from rpcsym.core.export import write_json

        write_json(self.to_dict(detail), path)

    def to_csv(self, path) -> None:
        """One row per mode: ``name, kind, real, imag`` (rad/s), ``freq_hz, damping_ratio`` and the participation
        ``p_<dof>`` of each DOF."""
        import csv

        dofs = list(self._modes[0].participation) if self._modes else []
        with open_atomic(path) as fh:  # no link followed, never truncated (rpcsym.core.outputs)
            w = csv.writer(fh)
            w.writerow(["name", "kind", "real", "imag", "freq_hz", "damping_ratio"] + [f"p_{d}" for d in dofs])
            for m in self._modes:
                w.writerow([m.name, m.kind, repr(m.real), repr(m.imag), repr(float(m.freq_hz)), repr(float(m.damping))]
                           + [repr(float(m.participation[d])) for d in dofs])

    def table(self) -> str:
        """A human-readable table: name, the paper's label where it differs, eigenvalue (rad/s), frequency
        (Hz), damping (%), content (group shares >= 0.05, largest first)."""
        from rpcsym.core.tables import format_table

        rows = []
        for m in self._modes:
            groups = [(v, g) for g, v in m.content.items() if g not in ("body", "rotor")]
            text = " ".join(f"{g} {v:.2f}" for v, g in sorted(groups, reverse=True) if v >= 0.05)
            freq = f"{m.freq_hz:.3f}" if m.kind == "oscillatory" else "-"
            damp = f"{100 * m.damping:.2f}" if m.kind != "zero" else "-"
            label = m.label if m.label and m.label != m.name else ("=" if m.label else "-")
            rows.append((m.name, label, f"{m.real:.4f}", f"{m.imag:.4f}", freq, damp, text))
        table = format_table(("mode", "paper label", "real (rad/s)", "imag (rad/s)", "freq (Hz)", "damping (%)",
                              "content"), rows)
        return table + ("\npaper label: the name of the root in the paper's Tables 2 and 3 ('=': the same; it "
                        "differs where the paper's name is not the mode's largest content)")

    @property
    def labels(self) -> tuple[str, ...]:
        """The paper's labels of the modes, in iteration order (``""`` where none)."""
        return tuple(m.label for m in self._modes)

    def by_label(self, label: str) -> Mode:
        """The mode the paper's Tables 2 and 3 call ``label`` (e.g. ``"roll_subsidence"``).

        Raises
        ------
        KeyError
            No mode carries the label; the message lists the labels present.
        """
        for m in self._modes:
            if m.label == label:
                return m
        raise KeyError(f"no mode labelled {label!r}; labels: {', '.join(l for l in self.labels if l)}")

    def get_label(self, label: str, default=None):
        """The mode labelled ``label``, or ``default``."""
        for m in self._modes:
            if m.label == label:
                return m
        return default


# ----------------------------------------------------------------------------------------------
# eigen-analysis


def _state_matrix(M, C, K, omega: float) -> np.ndarray:
    """First-order state matrix in seconds for ``M q'' + C q' + K q = 0`` with ``' = d/dpsi``."""
    n = np.shape(M)[-1]
    return first_order(M, C, K, np.zeros((n, 1)), np.zeros((1, n)), omega, 1.0)[0]


def _weights_from_mass(M) -> np.ndarray:
    w = np.abs(np.diag(np.asarray(M, dtype=float))).copy()
    w[~np.isfinite(w) | (w <= 0)] = 1.0
    return w


def _normalise(x: np.ndarray, weights: np.ndarray) -> np.ndarray:
    n = len(weights)
    q = x[:n]
    wq = np.sqrt(weights) * q
    nrm = np.linalg.norm(wq)
    if nrm == 0:
        nrm = np.linalg.norm(x) or 1.0
    j = int(np.argmax(np.abs(wq)))
    phase = q[j] / abs(q[j]) if q[j] != 0 else 1.0
    return x / (nrm * phase)


def _zero_basis(V: np.ndarray, n: int) -> list[np.ndarray]:
    """Rotate a basis of a (near-)null eigenspace towards single degrees of freedom (see module doc)."""
    k = V.shape[1]
    Vn = V / np.linalg.norm(V, axis=0)
    U, s, _ = np.linalg.svd(Vn, full_matrices=False)
    r = max(1, int(np.sum(s > 1e-6 * s[0])))
    Q = U[:, :r]
    basis: list[np.ndarray] = []
    for _ in range(r):
        rows = np.linalg.norm(Q[:n], axis=1)
        j = int(np.argmax(rows))
        v = Q @ Q[j].conj()
        v = v / np.linalg.norm(v)
        basis.append(v)
        Qd = Q - np.outer(v, v.conj() @ Q)
        U2, s2, _ = np.linalg.svd(Qd, full_matrices=False)
        Q = U2[:, : Q.shape[1] - 1]
        if Q.shape[1] == 0:
            break
    # defective cluster (rank r < k): the extra roots share the eigenvectors found
    return [basis[i % len(basis)] for i in range(k)]


def _residuals(A: np.ndarray, lam: np.ndarray, V: np.ndarray) -> np.ndarray:
    return np.linalg.norm(A @ V - V * lam, axis=0) / np.maximum(np.linalg.norm(V, axis=0), 1e-300)


#: eigenvector residuals ``|A v - lambda v| / |v|`` (relative to ``max(|A|, 1)``) accepted from ``dgeev``
FAST_EIG_RTOL = 1e-10


def _eig(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigen-decomposition: ``numpy.linalg.eig`` (LAPACK ``dgeev``) with a residual check, else QZ on ``(A, I)``.

    ``dgeev`` balances the matrix first; with the attitude columns of the state matrix zero up to rounding
    (entries ~1e-16) the balancing scaling can return wrong eigenvectors (residuals of order ``|A|``). Every
    eigenvector's residual is therefore checked (:data:`FAST_EIG_RTOL`); where one fails, the QZ algorithm
    ``dggev`` (which permutes but does not scale with ``B = I``) decomposes the matrix instead.
    """
    scale = max(float(np.linalg.norm(A)), 1.0)
    lam, V = np.linalg.eig(A)
    if np.all(_residuals(A, lam, V) <= FAST_EIG_RTOL * scale):
        return lam, V
    import scipy.linalg

    lam, V = scipy.linalg.eig(A, np.eye(A.shape[0]))
    res = _residuals(A, lam, V)
    if not np.all(res <= 1e-6 * scale):
        raise ValueError("eigen-decomposition failed: eigenvector residuals too large "
                         f"(max {res.max():.3g} for |A| = {np.linalg.norm(A):.3g})")
    return lam, V


_COORDINATES: dict[tuple, Any] = {}


def _coordinates(states: tuple[str, ...], cyclic: tuple[str, ...]):
    """:func:`rpcsym.core.mode_naming.coordinate_groups`, once per (states, cyclic)."""
    hit = _COORDINATES.get((states, cyclic))
    if hit is None:
        hit = _COORDINATES.setdefault((states, cyclic), coordinate_groups(states, cyclic))
    return hit


def modes_from_state_matrix(A: np.ndarray, omega: float, weights: Sequence[float], *,
                            zero_tol: float | None = None, min_score: float = 0.05,
                            states: Sequence[str] = DOFS, cyclic: Sequence[str] = CYCLIC) -> ModeSet:
    """Named modes of a first-order system ``x' = A x`` with ``x = [q, dq/dt]`` (seconds).

    Parameters
    ----------
    A : ndarray, shape (2n, 2n)
        State matrix in seconds; ``q`` in the order of ``states``.
    omega : float
        Rotor speed, rad/s (the whirl rule compares fixed-frame frequencies with it).
    weights : array_like, shape (n,)
        Energy weights of the coordinates (``|diag M|``).
    zero_tol : float, optional
        Roots with ``|lambda| <= zero_tol`` (rad/s) are zero roots; default ``1e-5 * omega``.
    min_score : float
        Smallest assignment score (module docstring) accepted for a reference name.
    states, cyclic : sequence of str
        The coordinates (default :data:`DOFS`) and those entering only through their rates.

    Returns
    -------
    ModeSet
    """
    A = np.asarray(A, dtype=float)
    states = tuple(states)
    n = len(states)
    if A.shape != (2 * n, 2 * n):
        raise ValueError(f"state matrix must be {2 * n}x{2 * n}, got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError("state matrix has non-finite entries")
    omega = float(omega)
    if not omega > 0:
        raise ValueError(f"omega must be > 0 rad/s, got {omega!r}")
    weights = np.asarray(weights, dtype=float)
    if weights.shape != (n,) or not np.all(np.isfinite(weights)) or np.any(weights <= 0):
        raise ValueError(f"weights must be {n} positive finite numbers, got {weights!r}")
    if zero_tol is None:
        zero_tol = 1e-5 * omega
    lam, V = _eig(A)
    zero = np.abs(lam) <= zero_tol
    entries: list[tuple[complex, np.ndarray, int]] = []
    if zero.any():
        idx = np.flatnonzero(zero)
        idx = idx[np.argsort(np.abs(lam[idx]), kind="stable")]
        for l, v in zip(lam[idx], _zero_basis(V[:, idx], n)):
            entries.append((complex(l), v, ZERO))
    for i in np.flatnonzero(~zero):
        l = complex(lam[i])
        if abs(l.imag) <= 1e-9 * abs(l):
            entries.append((complex(l.real, 0.0), V[:, i].real.astype(complex), REAL))
        elif l.imag > 0:
            entries.append((l, V[:, i], OSCILLATORY))
    vecs = [_normalise(np.asarray(v, dtype=complex), weights) for _, v, _ in entries]
    lams = np.array([[l for l, _, _ in entries]], dtype=complex)
    kinds = np.array([[k for _, _, k in entries]], dtype=np.int8)
    qs = np.array([v[:n] for v in vecs], dtype=complex).reshape(1, len(entries), n)
    coords = _coordinates(states, tuple(cyclic))
    named = name_modes(lams, qs, weights[None, :], omega, coords, kinds=kinds, min_score=min_score)
    modes = []
    for k, ((l, _, kind), v) in enumerate(zip(entries, vecs)):
        v.setflags(write=False)
        mag = abs(l)
        if kind == ZERO:
            freq, damp = 0.0, 0.0
        elif kind == REAL:
            freq, damp = 0.0, (-1.0 if l.real > 0 else 1.0)
        else:
            freq, damp = l.imag / (2 * math.pi), -l.real / mag
        content = {g: float(a[0, k]) for g, a in named.shares.items()}
        whirl = {g: float(a[0, k]) for g, a in named.whirl.items()}
        modes.append(Mode(str(named.names[0, k]), l, float(freq), float(damp), v,
                          dict(zip(states, map(float, named.participation[0, k]))), KIND_NAMES[kind], whirl,
                          str(named.labels[0, k]), content))
    return ModeSet(modes, omega, weights)


def modes_from_matrices(M, C, K, omega: float, **kwargs) -> ModeSet:
    """Named modes of ``M q'' + C q' + K q = 0`` (non-dimensional, ``' = d/dpsi``, ``psi = omega t``).

    Parameters
    ----------
    M, C, K : array_like, shape (n, n)
        Non-dimensional matrices, ``q`` in the order of ``states`` (default :data:`DOFS`).
    omega : float
        Rotor speed, rad/s; eigenvalues are returned in rad/s (``s = omega * s_psi``).
    **kwargs
        ``zero_tol``, ``min_score``, ``states``, ``cyclic``: see :func:`modes_from_state_matrix`.
    """
    M, C, K = (np.asarray(X, dtype=float) for X in (M, C, K))
    n = len(kwargs.get("states", DOFS))
    for nm, X in (("M", M), ("C", C), ("K", K)):
        if X.shape != (n, n):
            raise ValueError(f"{nm} must be {n}x{n}, got shape {X.shape}")
    return modes_from_state_matrix(_state_matrix(M, C, K, float(omega)), omega, _weights_from_mass(M),
                                   **kwargs)


def compute_modes(vehicle, *, zero_tol: float | None = None, min_score: float = 0.05) -> ModeSet:
    """Every eigenvalue of a :class:`rpcsym.Rotorcraft`, as named modes.

    Parameters
    ----------
    vehicle : Rotorcraft
        The vehicle; its ``state_space()`` gives the 2n-state matrix, its ``M`` the energy weights and its
        ``states`` / ``cyclic`` the coordinates.
    zero_tol : float, optional
        Roots with ``|lambda| <= zero_tol`` (rad/s) are zero (attitude) roots; default ``1e-5 * Omega``.
    min_score : float
        Smallest assignment score accepted for a reference name (see the module docstring).

    Returns
    -------
    ModeSet
        One :class:`Mode` per complex pair and per real root (2n eigenvalues in all), named by the rule of
        the module docstring, iterated in the order of :data:`MODE_NAMES`.
    """
    A = vehicle.state_space()[0]
    return modes_from_state_matrix(A, vehicle.params.omega, _weights_from_mass(vehicle.M),
                                   zero_tol=zero_tol, min_score=min_score,
                                   states=getattr(vehicle, "states", DOFS), cyclic=getattr(vehicle, "cyclic", CYCLIC))


# ----------------------------------------------------------------------------------------------
# tracking


def mac(a: np.ndarray, b: np.ndarray) -> float:
    """Modal assurance criterion ``|a^H b|^2 / ((a^H a)(b^H b))`` between two (complex) vectors."""
    a = np.asarray(a, dtype=complex)
    b = np.asarray(b, dtype=complex)
    den = np.vdot(a, a).real * np.vdot(b, b).real
    if den == 0:
        return 0.0
    return float(abs(np.vdot(a, b)) ** 2 / den)


class ModeTracks(Mapping[str, np.ndarray]):
    """Eigenvalues (rad/s) of each tracked mode along a sweep: ``tracks[name]`` is a complex array.

    A step where a mode is absent (root structure changed) holds ``nan + nan j``.

    Attributes
    ----------
    modesets : list of ModeSet
        The mode sets of the sweep, relabelled with the tracked names.
    """

    def __init__(self, tracks: dict[str, np.ndarray], modesets: list[ModeSet]):
        self._tracks = tracks
        self.modesets = modesets

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._tracks[name]
        except KeyError:
            raise KeyError(f"no tracked mode {name!r}; modes: {', '.join(self._tracks)}") from None

    def __iter__(self):
        return iter(self._tracks)

    def __len__(self) -> int:
        return len(self._tracks)

    def __repr__(self) -> str:
        return f"ModeTracks({len(self.modesets)} steps: {', '.join(self._tracks)})"

    def freq_hz(self, name: str) -> np.ndarray:
        """Frequency (Hz) of one tracked mode at every step (0 where the root is real)."""
        return np.abs(self[name].imag) / (2 * np.pi)

    def damping(self, name: str) -> np.ndarray:
        """Damping ratio of one tracked mode at every step (0 where it is a zero root)."""
        lam = self[name]
        mag = np.abs(lam)
        with np.errstate(invalid="ignore", divide="ignore"):
            d = np.where(mag > 0, -lam.real / mag, 0.0)
        for k, ms in enumerate(self.modesets):
            m = ms.get(name)
            if m is not None and m.kind == "zero":
                d[k] = 0.0
        return d


def _shape(mode: Mode, weights: np.ndarray) -> np.ndarray:
    return np.sqrt(weights) * mode.q


def _similarity(a: np.ndarray, lam_a: complex, b: np.ndarray, lam_b: complex, floor: float) -> float:
    """MAC times eigenvalue proximity, over both members of a conjugate pair (see :func:`track_modes`)."""
    best = 0.0
    for bb, lb in ((b, lam_b), (np.conj(b), np.conj(lam_b))):
        d = abs(lam_a - lb) / (0.5 * (abs(lam_a) + abs(lb)) + floor)
        best = max(best, mac(a, bb) * math.exp(-2.0 * d))
    return best


def track_modes(items: Iterable, *, min_mac: float = 0.1) -> ModeTracks:
    """Keep mode names attached to the same physical mode through a parameter sweep.

    The names of the first step are kept (its own naming, or any labels given to it, e.g. by
    :meth:`ModeSet.renamed`). At each later step the modes are matched one-to-one with the modes of
    the previous steps (the last known shape of every name seen so far) by maximising the similarity
    ``MAC(sqrt(w) q_prev, sqrt(w) q) * exp(-2 |lambda_prev - lambda| / (0.5 (|lambda_prev| + |lambda|)
    + 0.01 Omega))``: the energy-weighted modal assurance criterion times an eigenvalue-proximity
    factor (which separates an attitude root from a subsidence of the same axis, and a regressive
    from a progressive mode of the same whirl). A pair is represented by either member: the
    similarity is the larger of those with ``(q, lambda)`` and ``(conj q, conj lambda)``, so a
    regressive mode whose frequency passes through zero (its ``Im > 0`` member then changes whirl
    direction) keeps its name. Exact ties are broken in favour of the step's own naming.

    A track is continued only by a root of the same kind (oscillatory, real, zero): when a pair
    splits into two real roots, or two real roots merge into a pair, the old track ends (``nan`` from
    then on) and the new roots start their own. A mode with no match (more roots than before, a
    change of kind, or a similarity below ``min_mac``) keeps its own name, suffixed if that name is
    taken; a name whose track ended may be taken up again later by a root of its kind.

    Parameters
    ----------
    items : iterable of Rotorcraft or ModeSet
        The successive steps of the sweep (small steps give reliable tracking).
    min_mac : float
        Smallest similarity accepted for a match.

    Returns
    -------
    ModeTracks
        ``tracks[name]`` is the array of eigenvalues (rad/s, ``Im >= 0`` member) at every step.
    """
    sets: list[ModeSet] = []
    for it in items:
        sets.append(it if isinstance(it, ModeSet) else compute_modes(it))
    if not sets:
        raise ValueError("track_modes needs at least one vehicle or ModeSet")
    nsteps = len(sets)
    first = sets[0]
    ref: dict[str, tuple[np.ndarray, complex]] = {m.name: (_shape(m, first.weights), m.eigenvalue) for m in first}
    ref_kind: dict[str, str] = {m.name: m.kind for m in first}
    tracks: dict[str, np.ndarray] = {}

    def _store(name, k, lam):
        if name not in tracks:
            tracks[name] = np.full(nsteps, complex(np.nan, np.nan))
        tracks[name][k] = lam

    for m in first:
        _store(m.name, 0, m.eigenvalue)
    out_sets = [first]
    for k in range(1, nsteps):
        cur = sets[k]
        ref_names = list(ref)
        modes = list(cur)
        scale_extra = 0.01 * cur.omega
        S = np.zeros((len(ref_names), len(modes)))
        for i, rn in enumerate(ref_names):
            shape_prev, lam_prev = ref[rn]
            for j, m in enumerate(modes):
                if m.kind != ref_kind[rn]:
                    continue
                S[i, j] = _similarity(shape_prev, lam_prev, _shape(m, cur.weights), m.eigenvalue, scale_extra)
                if rn == m.name:
                    S[i, j] += 1e-9
        from scipy.optimize import linear_sum_assignment

        rows, cols = linear_sum_assignment(-S)
        mapping: dict[str, str] = {}
        used: set[str] = set()
        for i, j in zip(rows, cols):
            if S[i, j] >= min_mac:
                mapping[modes[j].name] = ref_names[i]
                used.add(ref_names[i])
        for m in modes:
            if m.name not in mapping:
                base, name, n = m.name, m.name, 1
                while name in used or name in ref:
                    n += 1
                    name = f"{base}_{n}"
                mapping[m.name] = name
                used.add(name)
        relabelled = ModeSet([replace(m, name=mapping[m.name]) for m in modes], cur.omega, cur.weights)
        for m in relabelled:
            _store(m.name, k, m.eigenvalue)
            ref[m.name] = (_shape(m, cur.weights), m.eigenvalue)
            ref_kind[m.name] = m.kind
        out_sets.append(relabelled)
    return ModeTracks(tracks, out_sets)
