"""Memory bounded at the ceilings (issue 23, item 7): the crossings are made in pieces, and the answer does not
depend on the pieces or on the path (one delay at a time, or the sorted search of many delays).

The peak memory itself is measured in benchmarks/MEMORY.md (tests never time or weigh anything); here the
pieces are made tiny so that every split is exercised, and compared with one piece."""
from __future__ import annotations

import numpy as np
import pytest

import rpcsym
from rpcsym.analysis.batch import BatchLoop, BatchMap
from rpcsym.analysis.stability import stability_map
from rpcsym.core import branches


@pytest.fixture(scope="module")
def smap():
    return stability_map(rpcsym.loop(rpcsym.Rotorcraft(), rpcsym.pilot(1)), f_max_hz=200.0, n=3000)


def _fresh(m):
    m._grid = None
    return m._core


def _crossings(m, taus, prune):
    case, j, w, G, k = _fresh(m).crossings(np.asarray(taus, dtype=float), prune)
    order = np.lexsort((k, w, j, case))
    return case[order], j[order], w[order], G[order], k[order]


TAUS = [np.linspace(0.0, 0.6, 4), np.linspace(0.0, 0.6, 23), np.r_[0.3, 0.01, 0.6, 0.01, 0.2, 0.45, 0.1, 0.0, 0.55,
                                                                   0.05, 0.33]]


@pytest.mark.parametrize("taus", TAUS, ids=["few", "many", "unsorted-repeated"])
@pytest.mark.parametrize("prune", [None, 1.5])
def test_pieces_do_not_change_the_crossings(monkeypatch, smap, taus, prune):
    ref = _crossings(smap, taus, prune)
    assert ref[0].size >= len(taus)
    for piece in (7, 61, 500):
        monkeypatch.setattr(branches, "PIECE", piece)
        got = _crossings(smap, taus, prune)
        if prune is None:  # every crossing, whatever the pieces
            for a, b in zip(ref, got):
                assert np.array_equal(a, b)
        else:  # pruned: pieces keep a superset, the final choice is the same set of crossings
            assert set(zip(ref[1].tolist(), ref[2].tolist())) <= set(zip(got[1].tolist(), got[2].tolist()))


@pytest.mark.parametrize("piece", [5, 97])
def test_critical_gains_equal_across_paths_and_pieces(monkeypatch, smap, piece):
    taus = np.linspace(0.0, 0.6, 31)
    ref = _fresh(smap).critical(taus, smap.PRUNE)
    monkeypatch.setattr(branches, "PIECE", piece)
    got = _fresh(smap).critical(taus, smap.PRUNE)
    monkeypatch.setattr(branches, "FEW_DELAYS", 1000)  # the one-delay-at-a-time path for all 31
    one_by_one = _fresh(smap).critical(taus, smap.PRUNE)
    monkeypatch.undo()
    for a, b, c in zip(ref, got, one_by_one):
        assert np.array_equal(a, b, equal_nan=True)
        assert np.allclose(a, c, rtol=1e-12, equal_nan=True)
    _fresh(smap)


def test_batched_maps_in_pieces_equal_single_maps(monkeypatch):
    """Blocks of cases (a Monte-Carlo chunk): the pieces split the rows; each row equals its single map."""
    base = rpcsym.bo105()
    params = [base.replace(nu_zeta=v) for v in (0.62, 0.66, 0.7)]
    taus = np.linspace(0.0, 0.5, 12)
    bl = BatchLoop(params, 1)
    ref = BatchMap(bl, f_max_hz=20.0, n=400).critical_gain(taus)
    monkeypatch.setattr(branches, "PIECE", 50)  # one grid row per block, many pieces per row
    got = BatchMap(bl, f_max_hz=20.0, n=400).critical_gain(taus)
    for a, b in zip(ref, got):
        assert np.allclose(a, b, rtol=1e-12, equal_nan=True)


def test_ranks_and_pieces_helpers():
    assert branches._ranks([2, 0, 3]).tolist() == [0, 1, 0, 1, 2]
    sizes = np.array([3, 1, 9, 2, 2, 0, 4])
    pieces = branches._pieces_of(sizes, budget=4)
    assert pieces[0][0] == 0 and pieces[-1][1] == sizes.size
    assert all(a[1] == b[0] for a, b in zip(pieces, pieces[1:]))
    assert all(sizes[lo:hi].sum() <= 4 or hi - lo == 1 for lo, hi in pieces)


def test_help_states_the_measured_peak():
    """The peak in ``rpcsym --help`` is the largest figure of benchmarks/MEMORY.md (one number, kept in step)."""
    import re
    from pathlib import Path

    from rpcsym.core import limits

    table = (Path(__file__).resolve().parents[1] / "benchmarks" / "MEMORY.md").read_text(encoding="utf-8")
    assert f"Peak measured at the ceilings: {limits.PEAK_MEMORY_MB} MB" in table
    rows = [r.split("|") for r in table.splitlines() if r.startswith("| `") or r.startswith("| Monte") or r.startswith("| the")]
    after = [int(n.replace(",", "")) for r in rows for n in re.findall(r"([\d,]+) MB", r[3])]
    assert len(after) >= 10
    assert max(after) <= limits.PEAK_MEMORY_MB < 1000
    assert f"{limits.PEAK_MEMORY_MB} MB" in limits.help_text()
