"""The paths users call, each against the floor or a peer measured in the same run (issue 21's goals).

Run: ``python benchmarks/bench_paths.py`` (or ``python -m benchmarks --only paths``). Rows, with the goal of each
as a ratio (ours / peer, lower is better; the table's ``peer / ours`` column is the inverse):

* ``Rotorcraft(p)`` and ``Rotorcraft(p).derivatives("omega")`` (a new vehicle each time) against one
  ``numpy.linalg.eigvals`` of its 12 x 12 state matrix: goals 0.3x and 0.5x; the raw compiled kernel (every
  matrix and derivative) is shown as the floor;
* ``.state_space()`` against one ``numpy.linalg.solve(M, [K C B])``;
* ``.modes()`` against one ``numpy.linalg.eig`` of the state matrix: goal 5x;
* ``rightmost_roots`` (pilot 1, G = 2.5, tau = 0.14 s, 10 roots) against python-control's Pade(16) of the delay,
  ``feedback`` and ``poles`` on the same loop: goal 1x (no slower);
* batched ``critical_gains`` at 3 delays (2000 cases, 1 process) per case, against a stacked
  ``numpy.linalg.eig`` of the same cases' 12 x 12 state matrices: goal 5x;
* the ``rpcsym modes`` and ``rpcsym margin --pilot 1`` processes against ``python -c "import numpy"``: goal 3x.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np

from _timing import best_of  # noqa: E402  (benchmarks/ is on sys.path when run as a script)

import rpcsym
from rpcsym.analysis.batch import critical_gains, parameter_array
from rpcsym.analysis.delay_roots import rightmost_roots
from rpcsym.model.loops import loop
from rpcsym.model.pilot_models import pilot

TAU, GAIN = 0.14, 2.5
DELAYS = (0.1, 0.2, 0.3)


def _row(**figure) -> dict:
    return dict(figure, load=round(os.getloadavg()[0], 2))


def _process(args: list[str], repeat: int = 5) -> float:
    env = dict(os.environ, MPLBACKEND="Agg")

    def once():
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)

    once()  # warm the file cache (and the compiled kernel's cache)
    return best_of(once, repeat)


def design_points(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return parameter_array({"nu_zeta": rng.uniform(0.55, 0.8, n), "lag_damping": rng.uniform(0.0, 0.03, n),
                            "lock_number": rng.normal(5.1, 0.3, n), "seat_height": rng.uniform(-1.0, 1.0, n),
                            "k_pzeta": rng.uniform(-0.3, 0.1, n)})


def run() -> list[dict]:
    """The figures as dicts ``name, seconds, peer, peer_seconds, goal, note``."""
    rows: list[dict] = []
    p = rpcsym.bo105()
    v = rpcsym.Rotorcraft(p)
    A = v.state_space()[0]
    from rpcsym.generated import residualized_derivatives as fused

    x = p.vector(fused.PARAMETERS)
    fused.matrices_and_derivatives(x)  # resolve (and if needed build) the compiled kernel
    t_eigvals = best_of(lambda: np.linalg.eigvals(A), 200, 20)
    t_kernel = best_of(lambda: fused.matrices_and_derivatives(x), 200, 20)
    t_ctor = best_of(lambda: rpcsym.Rotorcraft(p), 200, 20)
    rows.append(_row(name="Rotorcraft(p)", seconds=t_ctor, peer="one 12x12 numpy.linalg.eigvals",
                     peer_seconds=t_eigvals, goal="<= 0.3x the peer",
                     note=f"kernel {fused.KERNEL}; the raw kernel (every matrix and derivative) {1e6 * t_kernel:.1f} us"))
    t_der = best_of(lambda: rpcsym.Rotorcraft(p).derivatives("omega"), 200, 20)
    rows.append(_row(name='Rotorcraft(p).derivatives("omega")', seconds=t_der,
                     peer="one 12x12 numpy.linalg.eigvals", peer_seconds=t_eigvals, goal="<= 0.5x the peer"))
    MCKB = np.concatenate([v.K, v.C, v.B], axis=1)
    t_solve = best_of(lambda: np.linalg.solve(v.M, MCKB), 200, 20)
    t_ss = best_of(v.state_space, 200, 20)
    rows.append(_row(name=".state_space()", seconds=t_ss, peer="one numpy.linalg.solve(M, [K C B])",
                     peer_seconds=t_solve))
    t_eig = best_of(lambda: np.linalg.eig(A), 100, 10)
    t_modes = best_of(v.modes, 30, 5)
    rows.append(_row(name=".modes()", seconds=t_modes, peer="one numpy.linalg.eig of the state matrix",
                     peer_seconds=t_eig, goal="<= 5x the peer"))

    L = loop(v, pilot(1))
    res = rightmost_roots(L, GAIN, TAU)
    t_roots = best_of(lambda: rightmost_roots(L, GAIN, TAU), 20, 5)
    try:
        import control as ct
    except ImportError:
        ct = None
    if ct is not None:
        H = L.to_control()

        def peer():
            num, den = ct.pade(TAU, 16)
            return ct.feedback(GAIN * ct.series(ct.tf2ss(ct.tf(num, den)), H)).poles()

        t_peer = best_of(peer, 20, 5)
        poles = peer()
        top = res.roots[:4]
        diff = max(np.min(np.abs(poles - s)) / abs(s) for s in top)
        rows.append(_row(name=f"rightmost_roots, tau {TAU} s, G {GAIN}, 10 roots", seconds=t_roots,
                         peer="python-control Pade(16) + feedback + poles", peer_seconds=t_peer,
                         goal="<= 1x the peer",
                         note=f"the peer's nearest poles to our 4 rightmost roots differ by {diff:.0e} relative"))

    P = design_points(2000)
    critical_gains(P[:50], 1, DELAYS)  # warm
    t_batch = best_of(lambda: critical_gains(P, 1, DELAYS, workers=1), 3) / len(P)
    from rpcsym.analysis.batch import batch_state_space

    As = batch_state_space(P)[0]
    t_stack = best_of(lambda: np.linalg.eig(As), 3) / len(P)
    rows.append(_row(name="batched critical_gains, 3 delays, 1 worker, per case", seconds=t_batch,
                     peer="stacked numpy.linalg.eig of the cases' state matrices, per case", peer_seconds=t_stack,
                     goal="<= 5x the peer"))

    t_numpy = _process([sys.executable, "-c", "import numpy"])
    for cmd in (["modes"], ["margin", "--pilot", "1"]):
        t = _process([sys.executable, "-m", "rpcsym", *cmd])
        rows.append(_row(name=f"`rpcsym {' '.join(cmd)}` process", seconds=t, peer='python -c "import numpy"',
                         peer_seconds=t_numpy, goal="<= 3x the peer"))
    return rows


def main() -> None:
    for r in run():
        ratio = r["seconds"] / r["peer_seconds"]
        print(f"{r['name']:55s} {1e6 * r['seconds']:10.1f} us  peer {1e6 * r['peer_seconds']:10.1f} us  "
              f"ours/peer {ratio:6.2f}x  {r.get('goal', '')}  load {r['load']}  {r.get('note', '')}")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"({time.perf_counter() - t0:.0f} s)")
