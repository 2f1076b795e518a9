"""The fused generated program: matrices and derivatives in one evaluation; Python and compiled kernels."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import importlib

import rpcsym
from rpcsym.generated import rigid_derivatives
from rpcsym.generated.models import MODELS as GENERATED

MODULES = {name: (importlib.import_module(f"rpcsym.generated.{name}"),
                  importlib.import_module(f"rpcsym.generated.{name}_derivatives")) for name in GENERATED}


def parameter_sets(n: int, seed: int, names=None) -> np.ndarray:
    """Sets scattered +/-10 % around the nominal BO105 (feedback couplings nonzero, integers integer), in the
    order ``names`` (default: those of the rigid model)."""
    names = list(names or rigid_derivatives.PARAMETERS)
    rng = np.random.default_rng(seed)
    p0 = rpcsym.bo105().replace(k_pbeta=0.1, k_pzeta=-0.1, lag_damping=0.01).vector(names)
    p = p0 * rng.uniform(0.9, 1.1, size=(n, p0.size))
    p[:, names.index("n_blades")] = rng.integers(3, 7, size=n)
    m, R = p[:, names.index("blade_mass")], p[:, names.index("radius")]
    p[:, names.index("blade_flap_inertia")] = m * R**2 / 3 * rng.uniform(1.0, 1.08, size=n)
    return p


def native_or_skip(dmod):
    try:
        dmod.matrices_and_derivatives(parameter_sets(1, 0, dmod.PARAMETERS)[0], kernel="native")
    except RuntimeError as exc:
        pytest.skip(f"no compiled kernel here: {exc}")


@pytest.mark.parametrize("variant", list(MODULES))
def test_fused_matrices_are_bit_for_bit_those_of_matrices(variant):
    mod, dmod = MODULES[variant]
    p = parameter_sets(6, 1, dmod.PARAMETERS)
    for k in range(p.shape[0]):
        fused, _ = dmod.matrices_and_derivatives(p[k], kernel="python")
        for name, a, b in zip("MCKBD", fused, mod.matrices(p[k])):
            assert a.shape == b.shape and np.array_equal(a, b), f"{variant} {name} at set {k}"
    batch, _ = dmod.matrices_and_derivatives(p.reshape(2, 3, -1), kernel="python")
    for name, a, b in zip("MCKBD", batch, mod.matrices(p.reshape(2, 3, -1))):
        assert a.shape == b.shape and np.array_equal(a, b), f"{variant} batched {name}"


@pytest.mark.parametrize("variant", list(MODULES))
def test_batch_equals_single_and_derivatives_is_the_second_half(variant):
    _, dmod = MODULES[variant]
    p = parameter_sets(5, 2, dmod.PARAMETERS)
    mats_b, ders_b = dmod.matrices_and_derivatives(p, kernel="python")
    n, q = len(dmod.PARAMETERS), len(dmod.STATES)
    assert [d.shape for d in ders_b] == [(5, n, q, q)] * 3 + [(5, n, q, 2), (5, n, 1, q)]
    for k in range(5):
        mats, ders = dmod.matrices_and_derivatives(p[k], kernel="python")
        for b, s in zip(mats_b + ders_b, mats + ders):
            np.testing.assert_allclose(b[k], s, rtol=1e-13, atol=1e-14)
        for a, b in zip(dmod.derivatives(p[k], kernel="python"), ders):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("variant", list(MODULES))
def test_compiled_kernel_matches_python(variant):
    """The C kernel runs the same program: same values to rtol 1e-14, one set and batches."""
    mod, dmod = MODULES[variant]
    native_or_skip(dmod)
    p = parameter_sets(8, 3, dmod.PARAMETERS)
    for k in range(p.shape[0]):
        py = dmod.matrices_and_derivatives(p[k], kernel="python")
        c = dmod.matrices_and_derivatives(p[k], kernel="native")
        for a, b in zip(c[0] + c[1], py[0] + py[1]):
            assert a.shape == b.shape
            scale = max(np.abs(b).max(), 1e-300)
            np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-14 * scale)
        for name, a, b in zip("MCKBD", c[0], mod.matrices(p[k])):
            np.testing.assert_allclose(a, b, rtol=1e-14, atol=0, err_msg=f"{variant} {name}")
    cb = dmod.matrices_and_derivatives(p.reshape(4, 2, -1), kernel="native")
    for k in range(p.shape[0]):
        c = dmod.matrices_and_derivatives(p[k], kernel="native")
        for a, b in zip(cb[0] + cb[1], c[0] + c[1]):
            assert np.array_equal(a.reshape((8,) + a.shape[2:])[k], b)


def test_bad_arguments():
    with pytest.raises(ValueError, match=f"expected {len(rigid_derivatives.PARAMETERS)} parameters"):
        rigid_derivatives.matrices_and_derivatives(np.zeros(3))
    with pytest.raises(ValueError, match="kernel must be"):
        rigid_derivatives.matrices_and_derivatives(parameter_sets(1, 0)[0], kernel="fortran")


def test_without_a_compiler_the_python_kernel_runs(tmp_path):
    """A plain install: no compiler and an empty cache give the Python kernel (and say why)."""
    code = ("import numpy as np, rpcsym\n"
            "from rpcsym.generated import rigid_derivatives as d\n"
            "p = rpcsym.bo105().vector(d.PARAMETERS)\n"
            "a = d.matrices_and_derivatives(p)\n"
            "b = d.matrices_and_derivatives(p, kernel='python')\n"
            "assert all(np.array_equal(x, y) for x, y in zip(a[0] + a[1], b[0] + b[1]))\n"
            "print(d.KERNEL, '|', d.NATIVE_ERROR)\n")
    env = dict(os.environ, CC=str(tmp_path / "no-such-cc"), RPCSYM_CACHE=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    kernel, error = out.stdout.strip().split(" | ")
    assert kernel == "python"
    assert "no-such-cc" in error or "No such file" in error


@pytest.mark.slow
def test_derivatives_equal_sympy_diff_of_the_entries():
    """Independent of the forward accumulation: sympy's own diff of every entry, lambdified, for parameters
    that reach the matrices along different paths (every parameter: tests/test_derivation.py, against finite
    differences), at two parameter sets."""
    sp = pytest.importorskip("sympy")
    import derive.cache
    from derive.symbols import P

    models = derive.cache.models()
    for name, subset in (("rigid", ("radius", "lock_number", "k_pbeta", "blade_flap_inertia", "twist")),
                         ("residualized", ("k_pzeta", "blade_mass"))):
        model, (_, dmod) = models[name], MODULES[name]
        names = list(dmod.PARAMETERS)
        syms = [P[n] for n in names]
        which = [names.index(n) for n in subset]
        mats = [getattr(model, m) for m in "MCKBD"]
        exprs = [mat.diff(syms[k]) for k in which for mat in mats]
        f = sp.lambdify(syms, exprs, "numpy")
        for p in parameter_sets(2, 4, names):
            ref = f(*p)
            _, ders = dmod.matrices_and_derivatives(p)
            for n_k, k in enumerate(which):
                for n_m, m in enumerate("MCKBD"):
                    r = np.array(ref[5 * n_k + n_m], dtype=float)
                    np.testing.assert_allclose(ders[n_m][k], r, rtol=1e-10, atol=1e-12 * max(1.0, np.abs(r).max()),
                                               err_msg=f"{name} d{m}/d{names[k]}")
