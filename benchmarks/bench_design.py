"""Margin design (``rpcsym.design``): one and four design variables, three pilots, as a ratio to one stability map.

Run: ``python benchmarks/bench_design.py`` (or ``python -m benchmarks --only design``). The peer, measured in the
same run, is one stability map from a parameter set: vehicle, loop of pilot 1, ``stability_map`` on 2000
frequencies (timed as a block of 40 maps, best of 3, like the designs). The target is 1.15 x the nominal lowest critical gain over
[0, 0.6 s] and the three pilots (so that a change is needed whatever the nominal physics). Goals: one variable
(``lag_damping``) under 2 s; four variables (``lag_damping, k_pzeta, k_pbeta, nu_theta``) with three pilots under
10 s and at most 50 maps' worth of work.
"""
from __future__ import annotations

import os

from _timing import best_of  # noqa: E402  (benchmarks/ is on sys.path when run as a script)

import rpcsym
from rpcsym.analysis.design import design, margin_points
from rpcsym.analysis.stability import stability_map
from rpcsym.model.loops import loop
from rpcsym.model.pilot_models import pilot

ONE = {"lag_damping": (0.0, 0.05)}
FOUR = {"lag_damping": (0.0, 0.05), "k_pzeta": (-0.3, 0.0), "k_pbeta": (-0.3, 0.3), "nu_theta": (8.0, 12.0)}


def one_map(params) -> None:
    stability_map(loop(rpcsym.Rotorcraft(params), pilot(1), cxy=params.cxy), n=2000, tau_max_s=0.6)


def run() -> list[dict]:
    """Figures as dicts ``name, seconds, peer, peer_seconds, goal, load, note``."""
    params = rpcsym.bo105()
    target = 1.15 * min(p.gain for p in margin_points(params))
    one_map(params)
    design(params, ONE, target=target, pilots=(1,))  # imports, compiled kernel
    # the peer is timed like the designs (best of 3 runs of a block of 40 maps of different designs), so that a
    # loaded machine inflates both alike
    variants = [params.replace(lag_damping=1e-4 * (i + 1)) for i in range(40)]
    t_map = best_of(lambda: [one_map(v) for v in variants], repeat=3) / len(variants)
    t_single = best_of(lambda: one_map(variants[0]), repeat=30)   # the luckiest single map, for the note
    rows = []
    for label, spec, pilots, goal_s in (("1 variable (lag_damping), 3 pilots", ONE, (1, 2, 3), 2.0),
                                        ("1 variable (lag_damping), pilot 1", ONE, (1,), 2.0),
                                        ("4 variables, 3 pilots", FOUR, (1, 2, 3), 10.0)):
        out = {}

        def solve():
            out["r"] = design(params, spec, target=target, pilots=pilots)

        t = best_of(solve, repeat=3)
        r = out["r"]
        worth = t / t_map
        goal = f"< {goal_s:g} s" + (", <= 50 maps" if len(spec) == 4 else "")
        rows.append({"name": f"design, {label}", "seconds": t, "peer": "one stability map (n=2000)",
                     "peer_seconds": t_map, "goal": goal, "load": round(os.getloadavg()[0], 2),
                     "note": (f"{worth:.1f} maps' worth ({t / t_single:.0f} against the best single map of "
                              f"{1e3 * t_single:.2f} ms); {r.iterations} iterations, {r.evaluations} design "
                              f"evaluations ({r.evaluations * len(pilots)} maps); feasible {r.feasible}")})
    return rows


if __name__ == "__main__":
    for row in run():
        print(f"{row['name']:44s} {row['seconds']:8.3f} s  = {row['seconds'] / row['peer_seconds']:6.1f} maps "
              f"(one map {1e3 * row['peer_seconds']:.2f} ms; goal {row['goal']}; load {row['load']}): {row['note']}")
