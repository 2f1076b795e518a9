"""Generated code: evaluation speed against sympy lambdify of the same matrices, and the derive wall time.

Run: ``python benchmarks/bench_codegen.py [--derive]``. Figures (issue 2 goals):

* one evaluation of all matrices + all parameter derivatives (goal < 50 us), beside one evaluation of
  ``sympy.lambdify`` of the same five matrices (matrices only) in the same run;
* 10^5 parameter sets in one batched call of ``matrices`` (goal < 0.5 s), beside the lambdified function
  broadcast over the same arrays;
* with ``--derive``: the wall time of ``python -m derive --check`` from scratch (goal < 60 s on 2 cores).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time

from pathlib import Path

import numpy as np

from _timing import best_of  # noqa: E402  (benchmarks/ is on sys.path when run as a script)

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # the derive package lives at the root

import rpcsym  # noqa: E402
from rpcsym.generated import residualized, residualized_derivatives, rigid, rigid_derivatives  # noqa: E402




def lambdified(variant: str):
    from derive.assemble import build
    from derive.symbols import PARAMETER_SYMBOLS
    import sympy as sp

    m = build(variant)
    whole = sp.lambdify(PARAMETER_SYMBOLS, [m.M, m.C, m.K, m.B, m.D], "numpy")
    # broadcasting peer: the nonzero entries, each lambdified expression evaluated on whole arrays
    entries = [e for mat in (m.M, m.C, m.K, m.B, m.D) for e in mat if e != 0]
    flat = sp.lambdify(PARAMETER_SYMBOLS, entries, "numpy")
    return whole, flat


def run(with_derive: bool = False) -> list[dict]:
    rows = []
    p = rpcsym.bo105().matrix_vector()
    batch = np.tile(p, (100_000, 1)) * np.random.default_rng(0).uniform(0.99, 1.01, (100_000, p.size))
    batch[:, 0] = 4
    for variant, mod, dmod in (("rigid", rigid, rigid_derivatives), ("residualized", residualized,
                                                                        residualized_derivatives)):
        f, f_flat = lambdified(variant)
        t_mat = best_of(lambda: mod.matrices(p), 5, 200)
        t_all = best_of(lambda: (mod.matrices(p), dmod.derivatives(p)), 5, 50)
        t_lam = best_of(lambda: f(*p), 5, 50)
        rows.append(dict(name=f"{variant}: one evaluation, matrices", seconds=t_mat, peer="lambdify matrices",
                         peer_seconds=t_lam))
        rows.append(dict(name=f"{variant}: one evaluation, matrices + 25 derivatives", seconds=t_all,
                         peer="lambdify matrices", peer_seconds=t_lam, goal="< 50 us"))
        t_b = best_of(lambda: mod.matrices(batch), 3)
        cols = [batch[:, i] for i in range(batch.shape[1])]
        t_bl = best_of(lambda: f_flat(*cols), 1)
        rows.append(dict(name=f"{variant}: 1e5 parameter sets, matrices", seconds=t_b,
                         peer="lambdify broadcast", peer_seconds=t_bl, goal="< 0.5 s"))
    if with_derive:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "derive", "--check", "--quiet"], check=False)
        rows.append(dict(name="python -m derive --check (from scratch)", seconds=time.perf_counter() - t0,
                         goal="< 60 s"))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--derive", action="store_true", help="also time python -m derive --check")
    args = parser.parse_args()
    for r in run(args.derive):
        line = f"{r['name']:55s} {r['seconds'] * 1e6:12.1f} us"
        if "peer_seconds" in r:
            line += f"   {r['peer']}: {r['peer_seconds'] * 1e6:12.1f} us   ratio peer/ours {r['peer_seconds'] / r['seconds']:.2f}"
        if "goal" in r:
            line += f"   (goal {r['goal']})"
        print(line)


if __name__ == "__main__":
    main()
