"""The nominal BO105 against the paper: Table 3 (residualized pitch, the calibrated model) and Table 2
(rigid control chain, same data, no refit: the validation of the residualization).

Tolerances (issue 4): each frequency within 2 %, lag regressive damping within 0.3 percentage points,
other dampings within 10 % relative, real roots within 5 %. A tolerance no physically plausible
calibration reaches is not loosened: the entry is marked xfail(strict=True) with the measured residual
(docs/model.md, "Agreement with Tables 2 and 3", says why).
"""
from __future__ import annotations

import numpy as np
import pytest

import rpcsym
from rpcsym.parameters.reference import table

#: entries the model does not reach, with the residual measured on the calibrated data file
KNOWN_MISSES = {
    (3, "pitch_subsidence", "real"): "ours -4.59 vs -3.28 rad/s (+40 %): the paper's residualization slows the "
                                     "pitch subsidence by 24 %; our static pitch moments leave it unchanged",
    (3, "flap_regressive", "freq"): "ours 1.271 vs 1.307 Hz (-2.8 %)",
    (3, "lag_progressive", "damping"): "ours 0.88 % vs 1.20 % (-27 %)",
    (3, "flap_progressive", "freq"): "ours 14.47 vs 14.04 Hz (+3.1 %): the paper's residualization lowers it 3.3 %, "
                                     "ours 0.9 %",
    (2, "pitch_subsidence", "real"): "ours -4.58 vs -4.29 rad/s (+6.8 %): the lag hinge the damper figures imply "
                                     "(0.0625 R, docs/model.md sec. 9) moves both body roots of the rigid chain",
    (2, "roll_subsidence", "real"): "ours -10.13 vs -10.81 rad/s (-6.2 %)",
    (2, "flap_regressive", "freq"): "ours 1.336 vs 1.298 Hz (+2.9 %)",
    (2, "lag_regressive", "freq"): "ours 2.268 vs 2.216 Hz (+2.4 %)",
    (2, "lag_progressive", "damping"): "ours 1.13 % vs 1.43 % (-21 %)",
}


def _cases():
    for tab in (3, 2):
        for name, ref in table(tab == 3).items():
            kinds = ("real",) if ref.freq_hz is None else ("freq", "damping")
            for kind in kinds:
                marks = []
                if (tab, name, kind) in KNOWN_MISSES:
                    marks = [pytest.mark.xfail(strict=True, reason=KNOWN_MISSES[(tab, name, kind)])]
                yield pytest.param(tab, name, kind, id=f"table{tab}-{name}-{kind}", marks=marks)


@pytest.fixture(scope="module")
def modesets():
    p = rpcsym.bo105()
    return {3: rpcsym.Rotorcraft(p, residualize=True).modes(), 2: rpcsym.Rotorcraft(p, residualize=False).modes()}


@pytest.mark.parametrize("tab,name,kind", list(_cases()))
def test_mode_against_table(modesets, tab, name, kind):
    ref = table(tab == 3)[name]
    mode = modesets[tab].get_label(name)
    assert mode is not None, f"no mode named {name}"
    lam = complex(mode.eigenvalue)
    if kind == "real":
        assert abs(lam.imag) == 0.0
        assert abs(lam.real - ref.real) <= 0.05 * abs(ref.real), f"{lam.real} vs {ref.real}"
    elif kind == "freq":
        assert abs(mode.freq_hz - ref.freq_hz) <= 0.02 * ref.freq_hz, f"{mode.freq_hz} vs {ref.freq_hz}"
    else:
        if name == "lag_regressive":
            assert abs(mode.damping - ref.damping) <= 0.003, f"{mode.damping} vs {ref.damping}"
        else:
            assert abs(mode.damping - ref.damping) <= 0.10 * ref.damping, f"{mode.damping} vs {ref.damping}"


def test_residualization_lowers_lag_regressive_damping(modesets):
    """The direction of the Table 2 -> Table 3 step (4.27 % -> 2.19 % in the paper)."""
    assert modesets[3].by_name("lag_regressive").damping < modesets[2].by_name("lag_regressive").damping - 0.005


def test_open_loop_stable(modesets):
    for ms in modesets.values():
        assert max(m.eigenvalue.real for m in ms if m.kind != "zero") < 0


def test_calibration_reproduces_data_file():
    """Re-running the calibration from the data file returns the data file's values (re-runnable)."""
    from rpcsym.analysis.calibrate import CALIBRATED, calibrate
    from rpcsym.model.hover_trim import apply_trim

    p = rpcsym.bo105()
    result = calibrate(apply_trim(p))
    for name, (lo, hi) in CALIBRATED.items():
        assert lo <= result.values[name] <= hi
        np.testing.assert_allclose(result.values[name], p[name], rtol=2e-4, atol=1e-6, err_msg=name)


def _lag_regressive_damping(**changes):
    p = rpcsym.bo105().replace(**changes)
    return rpcsym.Rotorcraft(p, residualize=False).modes().by_name("lag_regressive").damping


def test_lag_damping_budget_directions():
    """The contributions the earlier independent derivations (docs/model.md sec. 10) lists, each alone, with the rigid chain (docs/model.md sec. 10)."""
    nominal = _lag_regressive_damping()
    beta0 = rpcsym.bo105().beta0
    # the aerodynamic damping alone leaves the lag regressive mode near neutral
    assert abs(_lag_regressive_damping(lag_structural_damping=0.0)) < 0.005
    # the airframe coupling costs damping
    assert _lag_regressive_damping(ixx=1e12, iyy=1e12) > nominal + 0.005
    # coning (Coriolis flap-lag coupling) costs damping, more coning costs more
    assert _lag_regressive_damping(beta0=0.0) > nominal + 0.003
    assert _lag_regressive_damping(beta0=2 * beta0) < nominal - 0.003
    # the induced-drag terms and the profile drag add a little
    assert nominal - 0.01 < _lag_regressive_damping(theta0=0.0, inflow=0.0) < nominal - 0.002
    assert nominal - 0.01 < _lag_regressive_damping(profile_drag=0.0) < nominal - 0.001


def test_seat_sign_sets_the_shape_of_the_boundary():
    """Seat below the centre of mass: the boundary rises toward zero delay and has its minimum at a few
    hundred ms; above: the roll part of H_YC flips sign, the lag-mode branch moves about half a period
    earlier, to a negative delay, and the critical gain at zero delay is within 15 % of the minimum (gain
    alone nearly destabilises, docs/model.md sec. 11: 1.08 times; the next branch's minimum lies about half a
    period later), against more than 1.5 times with the seat below."""
    def shape(h):
        smap = rpcsym.stability_map(rpcsym.loop(rpcsym.Rotorcraft(rpcsym.bo105().replace(seat_height=h)),
                                                rpcsym.pilot(1)))
        return smap.min_gain(), float(smap.critical_gain(0.0).gain)

    (below, g0_below), (above, g0_above) = shape(-0.5), shape(0.5)
    assert 0.15 < below.delay_s < 0.35 and 1.5 < below.gain < 5
    assert g0_below > 1.5 * below.gain
    assert g0_above < 1.15 * above.gain
    assert abs(above.delay_s - below.delay_s - 0.5 / below.freq_hz) < 0.05
