"""Frequency responses of state-space systems (modal form, or a complex Schur form), and the vehicle's H_YC, H_YS.

The transfer matrix ``H(s) = C (sI - A)^-1 B + D`` is evaluated in one of two ways, chosen once per system:

* **modal form** where the eigenvectors are well conditioned: ``A = V diag(lambda) V^-1`` once, residues
  ``R_i = (C V)_{:,i} (V^-1 B)_{i,:}``; then ``H(s) = sum_i R_i / (s - lambda_i) + D`` costs ``O(n)`` per
  frequency (a vector operation over the frequencies per pole). Its error exceeds that of a backward-stable
  solve by at most about the condition number ``kappa(V)`` of the eigenvector matrix, so it is used only
  when ``kappa(V) <= MAX_MODAL_CONDITION`` (the BO105 models: 40-75);
* **complex Schur form** otherwise (repeated, defective or nearly defective eigenvalues): ``A = Z T Z^H``
  (``T`` upper triangular, ``Z`` unitary), ``B~ = Z^H B``, ``C~ = C Z``; for all frequencies at once
  ``(sI - T) X = B~`` is solved by back-substitution, ``X_i = (B~_i + sum_{j>i} T_ij X_j) / (s - T_ii)``,
  and ``H = C~ X + D``: exact for any ``A``, ``O(n^2)`` per frequency.

Both cost less than the ``O(n^3)`` of a dense solve per frequency. ``StateSpaceResponse.method`` says
which one a system uses.
"""
from __future__ import annotations

import numpy as np

__all__ = ["StateSpaceResponse", "vehicle_response", "as_complex_frequencies", "MAX_MODAL_CONDITION"]

#: Frequencies per block of the back-substitution (keeps the working set of a 15-state system in cache).
_CHUNK = 4096

#: Largest condition number ``||V||_F ||V^-1||_F / n`` of the eigenvector matrix (unit columns) for which the
#: modal form is used; above it (defective or nearly defective eigenvalues) the Schur form is.
MAX_MODAL_CONDITION = 1e3

#: Up to this many frequencies times poles, the modal sum is one broadcast (fewer numpy calls); above it, a
#: loop over the poles on cache-sized blocks (less memory traffic).
_BROADCAST = 4096


def as_complex_frequencies(s, name: str = "s") -> np.ndarray:
    """``s`` as a complex array, checked to be finite.

    Raises
    ------
    ValueError
        Non-numeric or non-finite entries.
    """
    try:
        arr = np.asarray(s, dtype=complex)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (complex) number or array of numbers") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (complex Laplace variable in rad/s)")
    return arr


class StateSpaceResponse:
    """Evaluator of ``H(s) = C (sI - A)^-1 B + D`` at many complex frequencies.

    The modal form of ``A`` (well-conditioned eigenvectors) or else its complex Schur form is computed once at
    construction; every call is then vectorised over the frequencies (see the module docstring).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix (real or complex).
    B : array_like, shape (n, m)
        Input matrix.
    C : array_like, shape (p, n)
        Output matrix.
    D : array_like, shape (p, m), optional
        Feedthrough (default zero).
    method : {"auto", "schur"}
        ``"auto"``: the modal form where the eigenvectors are well conditioned, else the Schur form;
        ``"schur"``: the Schur form always.

    Attributes
    ----------
    method : str
        ``"modal"`` or ``"schur"`` (the evaluation in use).

    Raises
    ------
    ValueError
        Inconsistent shapes or non-finite entries.

    Examples
    --------
    >>> import numpy as np
    >>> h = StateSpaceResponse([[-1.0]], [[1.0]], [[1.0]])
    >>> complex(h.siso(1j)).real
    0.5
    """

    def __init__(self, A, B, C, D=None, method: str = "auto"):
        if method not in ("auto", "schur"):
            raise ValueError(f"method must be 'auto' or 'schur', got {method!r}")
        A = np.atleast_2d(np.asarray(A))
        B = np.asarray(B)
        C = np.asarray(C)
        if B.ndim == 1:
            B = B[:, None]
        if C.ndim == 1:
            C = C[None, :]
        n = A.shape[0]
        if A.ndim != 2 or A.shape != (n, n):
            raise ValueError(f"A must be square, got shape {A.shape}")
        if B.ndim != 2 or B.shape[0] != n:
            raise ValueError(f"B must have {n} rows (the states of A), got shape {B.shape}")
        if C.ndim != 2 or C.shape[1] != n:
            raise ValueError(f"C must have {n} columns (the states of A), got shape {C.shape}")
        p, m = C.shape[0], B.shape[1]
        if D is None:
            D = np.zeros((p, m))
        D = np.asarray(D)
        if D.size != p * m:
            raise ValueError(f"D must have shape ({p}, {m}), got {D.shape}")
        D = D.reshape(p, m)
        for name, mat in (("A", A), ("B", B), ("C", C), ("D", D)):
            if not np.all(np.isfinite(mat)):
                raise ValueError(f"{name} has non-finite entries")
        self.A, self.B, self.C, self.D = A, B, C, D
        self._D = D.astype(complex)
        modal = _modal_form(A, B, C) if method == "auto" else None
        if modal is not None:
            self.method = "modal"
            self._diag, self._R = modal
            return
        self.method = "schur"
        import scipy.linalg  # here, not at import: commands that never evaluate a response start faster

        T, Z = scipy.linalg.schur(A.astype(complex), output="complex")
        self._T = T
        self._diag = np.diag(T).copy()
        self._Bt = Z.conj().T @ B
        self._Ct = C @ Z

    @property
    def shape(self) -> tuple[int, int]:
        """``(outputs, inputs)``."""
        return self.C.shape[0], self.B.shape[1]

    @property
    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A`` (those of the modal form, or the diagonal of the Schur form)."""
        return self._diag.copy()

    def __call__(self, s) -> np.ndarray:
        """Evaluate the transfer matrix.

        Parameters
        ----------
        s : complex or array_like
            Laplace variable(s) in rad/s, any shape.

        Returns
        -------
        ndarray, complex, shape ``(p, m) + s.shape``
            ``H(s)``; ``inf``/``nan`` where ``s`` is an eigenvalue of ``A``.
        """
        return self._blocks(s, derivative=False)

    def derivative(self, s) -> np.ndarray:
        """``dH/ds = -C (sI - A)^-2 B`` at ``s`` (two back-substitutions); shape ``(p, m) + s.shape``."""
        return self._blocks(s, derivative=True)

    def _blocks(self, s, derivative: bool) -> np.ndarray:
        s = as_complex_frequencies(s)
        flat = s.reshape(-1)
        p, m = self.shape
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.method == "modal":
                return self._modal(flat, derivative).reshape(self.shape + s.shape)
            out = np.empty((p, m, flat.size), dtype=complex)
            step = max(1, _CHUNK // m)
            for start in range(0, flat.size, step):
                out[:, :, start:start + step] = self._evaluate(flat[start:start + step], derivative)
        return out.reshape(self.shape + s.shape)

    def _modal(self, s: np.ndarray, derivative: bool) -> np.ndarray:
        """``sum_i R_i / (s - lambda_i) + D`` (or ``-sum_i R_i / (s - lambda_i)^2``), shape ``(p * m, s.size)``."""
        lam, R = self._diag, self._R  # (n,), (p * m, n)
        pm, k = R.shape[0], s.size
        if k * lam.size <= _BROADCAST:  # few frequencies: one broadcast
            t = 1.0 / (s[:, None] - lam)
            if derivative:
                t *= t
            H = np.einsum("kn,pn->pk", t, R)  # no BLAS call (a threaded BLAS is slow on thin products)
            return -H if derivative else H + self._D.reshape(pm, 1)
        H = np.empty((pm, k), dtype=complex)
        buf = np.empty(min(k, _CHUNK), dtype=complex)
        for a in range(0, k, _CHUNK):
            sa, h = s[a:a + _CHUNK], H[:, a:a + _CHUNK]
            t = buf[:sa.size]
            h[...] = 0.0 if derivative else self._D.reshape(pm, 1)
            for i, li in enumerate(lam):
                np.subtract(sa, li, out=t)
                if pm == 1 and not derivative:
                    np.divide(R[0, i], t, out=t)
                    h[0] += t
                    continue
                np.divide(1.0, t, out=t)
                if derivative:
                    np.multiply(t, t, out=t)
                    h -= R[:, i, None] * t
                else:
                    h += R[:, i, None] * t
        return H

    def _solve(self, st: np.ndarray, R: np.ndarray) -> np.ndarray:
        """In place: ``R <- (sI - T)^-1 R``, column by column.

        For ``i = n-1, ..., 0``: ``X_i = R_i / (s - T_ii)``, then ``R_j += T_ji X_i`` for ``j < i``. Only numpy
        ufuncs (no BLAS call): a threaded BLAS on busy cores slows these thin products down by orders of
        magnitude.
        """
        T, diag = self._T, self._diag
        for i in range(T.shape[0] - 1, -1, -1):
            R[i] /= st - diag[i]
            if i:
                R[:i] += T[:i, i, None] * R[i]
        return R

    def _evaluate(self, s: np.ndarray, derivative: bool = False) -> np.ndarray:
        """``H(s)`` (or ``dH/ds``) for a 1-D block of ``s``, shape ``(p, m, s.size)``."""
        Bt = self._Bt
        m = Bt.shape[1]
        k = s.size
        st = np.tile(s, m) if m > 1 else s
        R = self._solve(st, np.repeat(Bt, k, axis=1))  # row i: state i, the inputs one after the other
        if derivative:
            R = -self._solve(st, R)
        H = np.einsum("pn,nk->pk", self._Ct, R).reshape(-1, m, k)
        if not derivative:
            H += self._D[:, :, None]
        return H

    def siso(self, s) -> np.ndarray:
        """Evaluate a single-input single-output system; the result has the shape of ``s``.

        Raises
        ------
        ValueError
            The system is not SISO.
        """
        if self.shape != (1, 1):
            raise ValueError(f"siso() needs a 1x1 system, this one is {self.shape[0]}x{self.shape[1]}")
        return self(s)[0, 0]


def _modal_form(A: np.ndarray, B: np.ndarray, C: np.ndarray):
    """``(poles, residues)`` of ``C (sI - A)^-1 B``, residues of shape ``(p * m, n)``; ``None`` where the
    eigenvector matrix is too ill-conditioned (``> MAX_MODAL_CONDITION``) for the modal form."""
    lam, V = np.linalg.eig(A)
    try:
        Vi = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        return None
    n = lam.size
    kappa = np.linalg.norm(V) * np.linalg.norm(Vi) / n  # Frobenius; unit columns: ||V||_F = sqrt(n)
    if not (np.isfinite(kappa) and kappa <= MAX_MODAL_CONDITION):
        return None
    Ct, Bt = C @ V, Vi @ B  # (p, n), (n, m)
    R = (Ct[:, None, :] * Bt.T[None, :, :]).reshape(-1, n)
    return lam, R


def vehicle_response(vehicle, s) -> tuple[np.ndarray, np.ndarray]:
    """Lateral seat acceleration per cyclic input of a vehicle, ``H_YC(s)`` and ``H_YS(s)``.

    Parameters
    ----------
    vehicle : rpcsym.Rotorcraft
        Anything with ``state_space()`` returning ``A, B, C, D`` with inputs ``[theta_1c, theta_1s]``
        (rad) and output the lateral seat acceleration (m/s^2).
    s : complex or array_like
        Laplace variable(s) in rad/s (use ``1j * omega`` for the frequency response).

    Returns
    -------
    H_YC, H_YS : ndarray, complex, shape of ``s``
        In (m/s^2)/rad.
    """
    H = StateSpaceResponse(*vehicle.state_space())(s)
    return H[0, 0], H[0, 1]
