"""The lag regressive peak measure of docs/model.md sec. 17 (``rpcsym.analysis.mode_peak``)."""
from __future__ import annotations

import pytest

import rpcsym
from rpcsym.analysis.mode_peak import mode_peak
from systems import uncoupled_bo105

UNCOUPLED = "residualized_uncoupled"  # the model of uncoupled_bo105 (roll-only seat)


def test_issue_figures():
    """2.5 dB on the uncoupled model (the figure issue 11 measured), 6.3 dB on the nominal (pitched flexure,
    seat with the recoil, lag hinge from the damper figures: docs/model.md sec. 9, 17.S)."""
    assert mode_peak(rpcsym.Rotorcraft(uncoupled_bo105(), model=UNCOUPLED)).peak_db == pytest.approx(2.5, abs=0.1)
    nominal = mode_peak(rpcsym.Rotorcraft())
    assert nominal.peak_db == pytest.approx(6.3, abs=0.1)
    assert abs(nominal.peak_freq_hz - nominal.mode_freq_hz) < 0.1


def test_less_damping_a_clearer_peak():
    """The peak rises as the damping falls: about 15 dB at 0.2 % lag damping on the uncoupled model."""
    p = uncoupled_bo105()
    low = p.replace(lag_structural_damping=0.0058)
    a, b = mode_peak(rpcsym.Rotorcraft(p, model=UNCOUPLED)), mode_peak(rpcsym.Rotorcraft(low, model=UNCOUPLED))
    assert 0.0 < b.mode_damping < 0.005 < a.mode_damping
    assert b.peak_db > a.peak_db + 10


def test_bad_arguments():
    v = rpcsym.Rotorcraft()
    with pytest.raises(ValueError, match="must exceed"):
        mode_peak(v, half_width_hz=0.5, background_offset_hz=0.5)
    with pytest.raises(ValueError, match="half_width_hz"):
        mode_peak(v, half_width_hz=-1.0)
    with pytest.raises(KeyError):
        mode_peak(v, mode="no_such_mode")
