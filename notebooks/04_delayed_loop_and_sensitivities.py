# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 04 The delayed loop beyond its boundary, and which design change buys the most margin
#
# The stability map of notebook 02 marks where a root pair of 1 + G_Y exp(-s tau_Y) H_nom(s) = 0 crosses
# the imaginary axis. Here, for the nominal loop (pilot 1, hover, SLS):
#
# 1. the rightmost characteristic roots of the delayed closed loop at one point (`rpcsym.rightmost_roots`);
# 2. the number of unstable roots over the whole (tau_Y, G_Y) plane (`rpcsym.count_map`);
# 3. time simulations just below and just above the lowest point of the boundary (`rpcsym.simulate`), whose
#    growth rate is the real part of the rightmost root;
# 4. the analytic sensitivities of the lowest point, ranked, and their tornado plot (`rpcsym.gradient`).
#
# `rpcsym report` writes the same analyses at full resolution ("Beyond the boundary" in `index.md`).

# %%
import matplotlib.pyplot as plt
import numpy as np

import rpcsym

vehicle = rpcsym.Rotorcraft()
L = rpcsym.loop(vehicle, rpcsym.pilot(1), cxy=vehicle.params.cxy)
smap = rpcsym.stability_map(L, tau_max_s=0.6)
g_min, tau_min, f_min = smap.min_gain()
print(f"lowest point of the boundary: G_min = {g_min:.4g} at tau_Y = {1e3 * tau_min:.1f} ms, {f_min:.3f} Hz")
print(f"critical gain at the simulator's 140 ms: {smap.critical_gain(0.14).gain:.4g}")

# %% [markdown]
# ## 1. Rightmost roots at a point
# At the simulator's point (2.5 x the nominal gain, 140 ms) and 10 % above the lowest point. Each loop root
# solves 1 + G e^{-s tau} H_nom(s) = 0 (the residual says how well); the attitude integrators at s = 0 are
# *fixed* roots that the seat acceleration does not see.

# %%
for gain, delay in [(2.5, 0.14), (1.1 * g_min, tau_min)]:
    r = rpcsym.rightmost_roots(L, gain, delay, n=6)
    print(f"G_Y = {gain:.3f}, tau_Y = {1e3 * delay:.0f} ms: {r.unstable_count} unstable roots")
    for s, res in zip(r.roots, r.residual):
        if s.imag >= 0:
            print(f"   s = {s.real:+9.4f} {s.imag:+9.4f}j rad/s  ({s.imag / (2 * np.pi):6.3f} Hz)  residual {res:.1e}")
print("fixed roots:", np.round(r.fixed, 6))

# %% [markdown]
# ## 2. Unstable roots over the plane
# Zero below the boundary; every branch crossed in the direction of the small arrows adds a pair.

# %%
cm = rpcsym.count_map(smap, delays=np.linspace(0.0, 0.6, 150), gains=np.geomspace(0.3, 10.0, 150))
ax = cm.plot(unit="s", points=[(0.14, 2.5, "simulator PAO (2.5 x nominal, 0.14 s)")])
ax.plot([tau_min], [g_min], "wo", markeredgecolor="k", label=f"lowest point G_min = {g_min:.3g}")
ax.legend(loc="upper right", fontsize=8);

# %% [markdown]
# ## 3. The delayed loop in time
# A 1 % stick pulse of 50 ms, at 0.9 and 1.1 x G_min at the delay of the lowest point. The envelope grows at
# the rate of the rightmost root: two independent computations (an exact discretisation in time, a spectral
# discretisation of the delay equation).

# %%
for factor in (0.9, 1.1):
    sim = rpcsym.simulate(L, factor * g_min, tau_min, t_end=20.0)
    root = rpcsym.rightmost_roots(L, factor * g_min, tau_min).rightmost
    print(f"{factor} x G_min: simulated growth rate {sim.growth_rate():+.4f} 1/s, "
          f"rightmost root real part {root.real:+.4f} 1/s")
sim.plot();

# %% [markdown]
# ## 4. Which design change buys the most margin?
# Analytic derivatives of the lowest point of the map (and of G_crit at 140 ms) with respect to every
# parameter, normalised p/G dG/dp: +1 means 1 % more of the parameter gives 1 % more margin. The status says
# whether the quantity is differentiable at all (a kink or a jump of the boundary is reported, not
# differentiated).

# %%
g = rpcsym.gradient(L, delay=0.14, modes=False)
print("lowest point:", g.min_gain["status"], "| G_crit at 140 ms:", g.critical["status"], g.critical["message"])
print(f"{'':>3s} {'parameter':<22s} {'value':>10s} {'unit':<8s} {'p/G dG/dp':>10s} {'dG/dp':>11s}")
for k, row in enumerate(g.ranked()[:10], 1):
    print(f"{k:3d} {row['name']:<22s} {row['value']:10.4g} {row['unit']:<8s} {row['normalised']:+10.3f} "
          f"{row['derivative']:+11.4g}")

# %%
fig, ax = plt.subplots(figsize=(8, 6))
g.plot(ax=ax, top=12)
fig.tight_layout()

# %% [markdown]
# A parameter at 0, like the lag damper, cannot be normalised; its derivative per unit still predicts the
# effect of a small damper. Check against the maps of modified vehicles: the prediction holds for a small
# damper; a larger one damps the lag-mode peak of |H_nom| below a second peak near 1.9 Hz, which then sets
# the lowest point (a different frequency and delay): the derivative is local.

# %%
dG = g.d_min_gain["lag_damping"]
for c_lag in (0.0005, 0.005):
    v2 = vehicle.replace(lag_damping=c_lag)
    exact = rpcsym.stability_map(rpcsym.loop(v2, rpcsym.pilot(1), cxy=v2.params.cxy)).min_gain()
    print(f"lag_damping 0 -> {c_lag:g}: G_min {g_min:.4f} -> predicted {g_min + c_lag * dG:.4f}, "
          f"map {exact.gain:.4f} (at {1e3 * exact.delay_s:.0f} ms, {exact.freq_hz:.2f} Hz)")
