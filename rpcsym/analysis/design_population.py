"""The optional Monte-Carlo constraint of :func:`rpcsym.design`: the probability that a pilot of a population is
unstable at ``G_Y = gain`` somewhere on the delay window, at most ``p_max`` (docs/design.md).

The pilots are drawn once (common random numbers: every design sees the same pilots), each field lognormal with the
mean and sample standard deviation of the three pilots of Table 1 (as ``rpcsym montecarlo``'s ``table1``
population). For pilot ``i`` the lowest ``ln G_crit`` over the window is the soft minimum of its local minima
(:mod:`rpcsym.analysis.margin_minima`), ``m_i = -h ln sum_j exp(-ln G_ij / h)``, and the probability is smoothed,
``p = mean_i sigma((ln gain - m_i) / h)`` with the logistic ``sigma`` and the bandwidth ``h`` (in ``ln G``; default
0.05, i.e. 5 % in gain): a finite sample's fraction is a step function of the design, the smoothed one is
differentiable (its gradient from the same ``dG/dx`` as the margin constraints). The plain fraction is reported
beside it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from rpcsym.analysis.batch import PILOT_FIELDS
from rpcsym.analysis.margin_minima import (DesignEvaluator, DesignState, FastLoop, local_minima, pilot_grid,
                                           point_gradient)
from rpcsym.core.limits import check_count, check_real
from rpcsym.model.pilot_models import Pilot

__all__ = ["PopulationRisk", "population_from_spec", "DEFAULT_POPULATION"]

#: Defaults of the ``population`` specification of :func:`rpcsym.design`.
DEFAULT_POPULATION: dict[str, Any] = {"samples": 100, "seed": 2026, "p_max": 0.05, "gain": 1.0, "bandwidth": 0.05}
#: At most this many pilots (each costs about one stability map per design evaluation).
SAMPLES_MAX = 2000


def _draw_pilots(samples: int, seed: int) -> list[Pilot]:
    from rpcsym.analysis.montecarlo import Distribution, table1_spread

    spread = table1_spread()
    u = np.clip(np.random.default_rng(seed).random((samples, len(PILOT_FIELDS))), 1e-300, 1.0 - 2.0**-53)
    cols = [Distribution("pilot", f, "lognormal", {"mean": spread[f][0], "std": spread[f][1]}).ppf(u[:, j])
            for j, f in enumerate(PILOT_FIELDS)]
    return [Pilot(**{f: float(c[i]) for f, c in zip(PILOT_FIELDS, cols)}, name=f"sample {i}") for i in range(samples)]


@dataclass(frozen=True, eq=False)
class PopulationRisk:
    """The population constraint: ``p_max``, the smoothing ``bandwidth``, the instability ``gain`` and the pilots."""

    samples: int
    seed: int
    p_max: float
    gain: float
    bandwidth: float
    pilots: tuple

    def to_dict(self) -> dict[str, Any]:
        return {"samples": self.samples, "seed": self.seed, "p_max": self.p_max, "gain": self.gain,
                "bandwidth": self.bandwidth, "population": "table1 (lognormal, mean and std of Table 1)"}

    def evaluate(self, ev: DesignEvaluator, st: DesignState) -> dict[str, Any]:
        """``p`` (smoothed), ``fraction`` (plain), and the per-pilot soft minima at one design (cached in the
        state)."""
        if "population" in st.extra:
            return st.extra["population"]
        if st.shared is None:
            raise ValueError("population: the vehicle's modal form is ill-conditioned at this design; the population "
                             "constraint needs it (drop the population or change the bounds)")
        vm, w, h = st.shared
        h_s, lg = self.bandwidth, math.log(self.gain)
        per = []
        for pl in self.pilots:
            fl = FastLoop(vm, pl)
            grid = pilot_grid(fl, w, h)
            pts = local_minima(fl, grid, ev.tau_min, ev.tau_max) if grid is not None else []
            per.append(pts)
        m = np.full(len(per), np.inf)
        for i, pts in enumerate(per):
            if pts:
                lnG = np.array([math.log(q.gain) for q in pts])
                lo = lnG.min()
                m[i] = lo - h_s * math.log(np.exp(-(lnG - lo) / h_s).sum())
        with np.errstate(over="ignore"):
            sig = 1.0 / (1.0 + np.exp((m - lg) / h_s))
        raw = float(np.mean([min((q.gain for q in pts), default=math.inf) < self.gain for pts in per]))
        out = {"p": float(sig.mean()), "fraction": raw, "points": per, "m": m, "sigma": sig}
        st.extra["population"] = out
        return out

    def gradient(self, ev: DesignEvaluator, st: DesignState) -> np.ndarray:
        """``dp/dx`` (n_vars,) of the smoothed probability."""
        d = self.evaluate(ev, st)
        if "grad" in d:
            return d["grad"]
        flat = [(i, q) for i, pts in enumerate(d["points"]) for q in pts]
        P = len(ev.names)
        g = np.zeros(P)
        if flat and P:
            Lp = ev.log_derivatives(st, np.array([q.w for _, q in flat]))
            h_s = self.bandwidth
            dm = np.zeros((len(d["points"]), P))
            j = 0   # index into flat (the points of pilot i are consecutive)
            for i, pts in enumerate(d["points"]):
                if not pts:
                    continue
                lnG = np.array([math.log(q.gain) for q in pts])
                wts = np.exp(-(lnG - lnG.min()) / h_s)
                wts /= wts.sum()
                for wt, q in zip(wts, pts):
                    dm[i] += wt * point_gradient(q, Lp[:, j]) / q.gain
                    j += 1
            sig = d["sigma"]
            g = np.mean((sig * (1.0 - sig))[:, None] * (-dm / h_s), axis=0)
        d["grad"] = g
        return g


def population_from_spec(spec: Mapping[str, Any] | None) -> PopulationRisk | None:
    """A :class:`PopulationRisk` from ``{"samples", "seed", "p_max", "gain", "bandwidth"}`` (missing keys: the
    defaults of :data:`DEFAULT_POPULATION`); ``None`` for ``None``. ``ValueError`` naming the key otherwise."""
    if spec is None:
        return None
    if not isinstance(spec, Mapping):
        raise ValueError("population: give a mapping {samples, seed, p_max, gain, bandwidth}")
    unknown = sorted(set(spec) - set(DEFAULT_POPULATION))
    if unknown:
        raise ValueError(f"population: unknown key {unknown[0]!r}; allowed {sorted(DEFAULT_POPULATION)}")
    s = {**DEFAULT_POPULATION, **spec}
    samples = check_count("population.samples", s["samples"], 1, SAMPLES_MAX)
    seed = check_count("population.seed", s["seed"], 0, 2**63 - 1)
    p_max = check_real("population.p_max", s["p_max"], 0.0, 1.0, "-", lower_open=True)
    gain = check_real("population.gain", s["gain"], 0.0, 1e6, "-", lower_open=True)
    bw = check_real("population.bandwidth", s["bandwidth"], 0.0, 1.0, "-", lower_open=True)
    return PopulationRisk(samples, seed, p_max, gain, bw, tuple(_draw_pilots(samples, seed)))
