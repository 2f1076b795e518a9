"""Loop frequency response: rpcsym against the numpy floor of the same evaluation and python-control, same run.

Run: ``python benchmarks/bench_frequency_response.py`` (or through ``python -m benchmarks``).

What is measured: ``Loop.frequency_response(w)`` (input checks, the vehicle's response through the gearing,
the pilot's transfer function), on 2000 (the Bode default) and 10^4 frequencies, for models of 12, 16 and
20 vehicle states. Peers, all in the same process:

* **numpy floor** (goal: ours within 2x of it, ratio >= 0.5): the least numpy arithmetic that evaluates
  ``c (jwI - A)^-1 b + d`` of the vehicle at these frequencies once ``A`` has been reduced, i.e. the modal sum
  ``sum_i r_i / (jw - lambda_i) + d`` with the poles and residues precomputed, no checks, no pilot: the
  faster of one broadcast ``(r / (s[:, None] - lam)).sum(1)`` and a loop over the poles with preallocated
  buffers. ``O(n)`` per frequency;
* the **Schur floor**: the bare in-place back-substitution ``(sI - T) x = b~`` on the complex Schur form
  (preallocated, no checks): ``O(n^2)`` per frequency, the robust form the runtime falls back to;
* ``method="schur"``: the runtime forced onto that fallback (the evaluation before the modal form);
* python-control ``frequency_response`` of the loop's state space (residualized, 10^4 frequencies).
"""
from __future__ import annotations

import os
import sys

import numpy as np
import scipy.linalg

from _timing import best_of  # noqa: E402  (benchmarks/ is on sys.path when run as a script)

import rpcsym
from rpcsym.model.loops import loop
from rpcsym.model.pilot_models import pilot
from rpcsym.model.transfer import StateSpaceResponse

MODELS = ("residualized", "pitt_peters", "detailed")
SIZES = (2000, 10_000)
CHUNK = 4096


def _row(**figure) -> dict:
    return dict(figure, load=round(os.getloadavg()[0], 2))


def modal_floor(A, b, c, d, s):
    """The fastest bare modal sum over ``s`` (poles and residues precomputed): returns (seconds, H)."""
    lam, V = np.linalg.eig(A)
    r = (c @ V) * np.linalg.solve(V, b)
    n, k = lam.size, s.size
    H = np.empty(k, complex)
    buf = np.empty(min(k, CHUNK), complex)

    def broadcast():
        return (r / (s[:, None] - lam)).sum(axis=1) + d

    def pole_loop():
        for a in range(0, k, CHUNK):
            sa, h = s[a:a + CHUNK], H[a:a + CHUNK]
            t = buf[:sa.size]
            h[...] = d
            for i in range(n):
                np.subtract(sa, lam[i], out=t)
                np.divide(r[i], t, out=t)
                h += t
        return H

    times = [best_of(f, repeat=15, number=3) for f in (broadcast, pole_loop)]
    return min(times), broadcast()


def schur_floor(A, b, c, d, s):
    """The bare back-substitution on the complex Schur form, preallocated: returns (seconds, H)."""
    T, Z = scipy.linalg.schur(A.astype(complex), output="complex")
    bt, ct, diag = Z.conj().T @ b, c @ Z, np.diag(T).copy()
    n, k = diag.size, s.size
    R = np.empty((n, k), complex)
    cols = [T[:i, i, None].copy() for i in range(n)]

    def solve():
        R[...] = bt[:, None]
        for i in range(n - 1, -1, -1):
            R[i] /= s - diag[i]
            if i:
                R[:i] += cols[i] * R[i]
        return np.einsum("n,nk->k", ct, R) + d

    return best_of(solve, repeat=15, number=3), solve()


def run() -> list[dict]:
    rows = []
    p1 = pilot(1)
    for model in MODELS:
        vehicle = rpcsym.Rotorcraft(model=model)
        L = loop(vehicle, p1)
        A, B, C, D = (np.asarray(m) for m in L._vehicle_ss)  # the vehicle through the gearing (SISO)
        b, c, d = B[:, 0], C[0], complex(D[0, 0])
        forced = StateSpaceResponse(A, B, C, D, method="schur")
        n = A.shape[0]
        for k in SIZES:
            w = 2 * np.pi * np.geomspace(0.1, 20.0, k)
            s = 1j * w
            ours = L.frequency_response(w)
            hv = L.vehicle_response(s)
            t_ours = best_of(lambda: L.frequency_response(w), repeat=15, number=3)
            t_floor, h_floor = modal_floor(A, b, c, d, s)
            t_schur, h_schur = schur_floor(A, b, c, d, s)
            t_forced = best_of(lambda: forced.siso(s), repeat=10, number=2)
            ref = np.array([c @ np.linalg.solve(si * np.eye(n) - A, b) for si in s[::50]]) + d
            err = max(np.max(np.abs(hv[::50] - ref) / np.abs(ref)), np.max(np.abs(h_floor[::50] - ref) / np.abs(ref)))
            us = lambda t: f"{1e6 * t / k:.3f}"  # noqa: E731
            rows.append(_row(
                name=f"loop frequency response, {model} ({n} vehicle states), {k} frequencies",
                seconds=t_ours, peer="numpy floor: bare modal sum of the vehicle", peer_seconds=t_floor,
                goal="ratio >= 0.5 (within 2x)",
                note=(f"us/frequency: ours {us(t_ours)} (method {L._vehicle_eval.method}, incl. pilot), floor "
                      f"{us(t_floor)}, Schur floor {us(t_schur)}, runtime forced to Schur {us(t_forced)}; "
                      f"max rel. diff. to a dense solve {err:.1e}")))
            assert np.all(np.isfinite(ours))
    # python-control on the loop's state space (the 15-state series connection), 10^4 frequencies
    import control

    L = loop(rpcsym.Rotorcraft(), p1)
    w = 2 * np.pi * np.geomspace(0.1, 20.0, 10_000)
    sys_ = control.ss(*L.state_space())
    ref = np.asarray(control.frequency_response(sys_, w).complex).reshape(-1)
    err = np.max(np.abs(L.frequency_response(w) - ref) / np.abs(ref))
    t_ours = best_of(lambda: L.frequency_response(w), repeat=15, number=3)
    t_ctrl = best_of(lambda: control.frequency_response(sys_, w), repeat=3)
    rows.append(_row(name="loop frequency response, residualized, 10000 frequencies", seconds=t_ours,
                     peer=f"python-control {control.__version__} frequency_response", peer_seconds=t_ctrl,
                     goal=">= 50", note=f"max rel. difference {err:.1e}"))
    # set-up once per loop: eigen-decomposition (modal) against the Schur form it replaced
    t_setup = best_of(lambda: loop(L.vehicle, p1), repeat=20, number=5)
    A, B, C, D = L._vehicle_ss
    t_eig = best_of(lambda: StateSpaceResponse(A, B, C, D), repeat=20, number=5)
    t_sch = best_of(lambda: StateSpaceResponse(A, B, C, D, method="schur"), repeat=20, number=5)
    rows.append(_row(name="set-up of the vehicle's evaluator (residualized): modal form", seconds=t_eig,
                     peer="Schur form", peer_seconds=t_sch, note=f"whole loop(vehicle, pilot): {1e6 * t_setup:.0f} us"))
    return rows


def main() -> None:
    print(f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f}")
    for r in run():
        ratio = r["peer_seconds"] / r["seconds"]
        print(f"{r['name']:72s} {1e3 * r['seconds']:8.3f} ms   {r['peer']}: {1e3 * r['peer_seconds']:8.3f} ms   "
              f"ratio peer/ours {ratio:6.2f}   {r.get('note', '')}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
