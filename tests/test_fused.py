"""The fused generated program: matrices and derivatives in one evaluation; Python and compiled kernels."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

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


@pytest.mark.parametrize("kernel", ["python", "native"])
def test_one_set_runs_on_python_floats_and_returns_fresh_writable_arrays(kernel):
    """The scalar path of the Python kernel computes on plain Python floats (not numpy scalars), and every call
    returns its own writable arrays (both kernels)."""
    import math

    if kernel == "native":
        native_or_skip(rigid_derivatives)
    p = parameter_sets(1, 5)[0]
    values = rigid_derivatives._values(p.tolist(), math)
    assert len(values) == rigid_derivatives._INDEX.size and all(type(v) is float for v in values)
    (M, *_), (dM, *_) = rigid_derivatives.matrices_and_derivatives(p, kernel=kernel)
    before = M.copy(), dM.copy()
    M[...] = 0.0
    dM[...] = 0.0
    (M2, *_), (dM2, *_) = rigid_derivatives.matrices_and_derivatives(p, kernel=kernel)
    assert np.array_equal(M2, before[0]) and np.array_equal(dM2, before[1])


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


def test_one_shared_loader():
    """The build/cache/ctypes code lives once, in generated/_native.py (checked in, equal to a fresh
    generation); every model module has only its C source and calls the loader."""
    pytest.importorskip("jinja2")
    from derive.codegen import ROOT, generate_native

    text = (ROOT / "generated" / "_native.py").read_text(encoding="utf-8")
    assert generate_native() == text, "generated/_native.py differs from a fresh generation (run python -m derive)"
    for name, (_, dmod) in MODULES.items():
        source = Path(dmod.__file__).read_text(encoding="utf-8")
        assert "_native.resolve(MODEL, _C_SOURCE" in source, name
        for loader_only in ("import ctypes", "subprocess", "tempfile", "hashlib"):
            assert loader_only not in source, f"{name}_derivatives.py still carries its own loader ({loader_only})"


def test_loader_disabled_and_unwritable_cache(tmp_path, monkeypatch):
    """RPCSYM_NATIVE=0 and a cache that cannot be created both give (None, reason), never an exception."""
    from rpcsym.generated import _native

    monkeypatch.setenv("RPCSYM_NATIVE", "off")
    native, error = _native.resolve("rigid", rigid_derivatives._C_SOURCE, len(rigid_derivatives.PARAMETERS), rigid_derivatives._SIZE)
    assert native is None and error == "RuntimeError: disabled by RPCSYM_NATIVE"
    monkeypatch.setenv("RPCSYM_NATIVE", "1")
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("RPCSYM_CACHE", str(blocker / "cache"))
    monkeypatch.setenv("CC", sys.executable)  # exists, but is no C compiler: the build fails
    monkeypatch.setattr(_native, "_PRIVATE", [])
    monkeypatch.setattr(_native, "_NOTES", set())
    native, error = _native.resolve("rigid", rigid_derivatives._C_SOURCE, len(rigid_derivatives.PARAMETERS), rigid_derivatives._SIZE)
    # the cache cannot be created: the build goes to a private folder (and says so), and fails there
    assert native is None and error.startswith("RuntimeError") and "failed (exit" in error
    assert _native._PRIVATE and _native._PRIVATE[0] != blocker / "cache"


@pytest.mark.slow
def test_derivatives_equal_sympy_diff_of_the_entries():
    """Independent of the forward accumulation: sympy's own diff of every entry, lambdified, for parameters
    that reach the matrices along different paths (every parameter: tests/test_derivation.py, against finite
    differences), at two parameter sets."""
    sp = pytest.importorskip("sympy")
    import derived
    from derive.symbols import P

    for name, subset in (("rigid", ("radius", "lock_number", "k_pbeta", "blade_flap_inertia", "twist")),
                         ("residualized", ("k_pzeta", "blade_mass"))):
        model, (_, dmod) = derived.model(name), MODULES[name]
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


# ---- the derivative part of the generator (derive/codegen.py), on small hand-made inputs -------------------------

def _tiny_model(compact=True):
    """A stand-in for a derived model (only M, C, K, B, D are read): entries with shared products, long sums of
    products (greedy Horner splitting), sin/cos/sqrt/powers, symmetric entries (equal outputs) and an entry
    free of some parameters."""
    sp = pytest.importorskip("sympy")
    from derive.symbols import P

    R, m, I, nb, th, lk = (P[n] for n in ("radius", "blade_mass", "blade_flap_inertia", "n_blades", "theta0",
                                          "lock_number"))
    from derive.assemble import Model

    h = sp.Symbol("tiny_h")  # a named definition (a line of its own that is neither a parameter nor x*)
    h_full = sp.sqrt(12 * I / m - 3 * R**2)

    def mats(s):
        a = m * R**2 * sp.cos(th) + I * lk * th / 8 + nb * m * R * s + 3 * m * R * th * lk - I * lk * R * s / 6
        b = lk * th**2 * (R * m + I * s) - sp.sin(th) * nb * I / R + m * R * s * lk
        return dict(M=sp.Matrix([[a, b], [b, a * b + I]]), C=sp.Matrix([[lk * a / 8, 0], [0, lk * nb * s]]),
                    K=sp.Matrix([[0, b / R], [m * s, 1 + th * a]]), B=sp.Matrix([[lk * th, 0], [0, lk * s]]),
                    D=sp.Matrix([[m * R, I * nb]]))

    if not compact:  # closed forms only: the generator splits them (Horner form) for the derivative graph
        return Model(name="tiny", per_blade={}, states=("q1", "q2"), **mats(h_full))
    return Model(name="tiny", per_blade={}, states=("q1", "q2"), definitions=((h, h_full),), compact=mats(h),
                 **mats(h_full))


@pytest.mark.parametrize("compact", [True, False], ids=["named-definition", "split"])
def test_fused_program_derivatives_equal_sympy_diff_on_a_small_model(compact):
    """Every derivative output of the generated program (after the Horner splitting, the vertex elimination,
    the joint CSE and the inlining) equals sympy's diff of the entry, evaluated to 30 digits: the
    accumulation is exact algebra, not an approximation."""
    sp = pytest.importorskip("sympy")
    from derive import codegen
    from derive.symbols import P

    model = _tiny_model(compact)
    prog = codegen._fused_program(model)
    assert any(str(s).startswith("w") for s, _ in prog["partials"]) != compact
    names = codegen.model_parameters(model)
    rng = np.random.default_rng(11)
    point = {P[n]: sp.Float(v, 30) for n, v in zip(names, rng.uniform(0.5, 1.5, len(names)))}
    point[P["blade_flap_inertia"]] = sp.Float(2, 30)  # 12 I/m - 3 R^2 > 0
    values = dict(point)
    for s, e in prog["primal"] + prog["partials"] + prog["accum"]:
        values[s] = e.xreplace(values).evalf(30)
    checked = 0
    for (mname, (i, j), _), red in zip(prog["outs"], prog["values"]):
        ref = getattr(model, mname)[i, j].xreplace(point).evalf(30)
        assert abs(red.xreplace(values).evalf(30) - ref) < 1e-20 * max(1, abs(ref))
    by_key = {(m, kij): d for m, kij, d in prog["dvalues"]}
    for mname in "MCKBD":
        mat = getattr(model, mname)
        for i in range(mat.shape[0]):
            for j in range(mat.shape[1]):
                for k, n in enumerate(names):
                    ref = sp.diff(mat[i, j], P[n]).xreplace(point).evalf(30)
                    got = by_key.get((mname, (k, i, j)))
                    if got is None:
                        assert abs(ref) < 1e-20, f"d{mname}[{i},{j}]/d{n} missing"
                        continue
                    got = got.xreplace(values).evalf(30)
                    assert abs(got - ref) <= 1e-20 * max(1, abs(ref)), f"d{mname}[{i},{j}]/d{n}"
                    checked += 1
    assert checked == len(prog["dvalues"]) > 20


def test_horner_splitting_keeps_every_value():
    """_split_nodes rewrites an expression over new named sub-expressions; substituted back, it is the same
    expression (sums of products with shared factors, a product with a sum inside, functions of sums)."""
    sp = pytest.importorskip("sympy")
    from derive import codegen

    a, b, c, d, e = sp.symbols("a b c d e")
    exprs = [3 * a * b * c + 2 * a * b * d - a * c * e / 6 + b * d * e + 7,
             a * (b * c + c * d + d * e + e * a) + sp.sin(a * b + c * d + e) * sp.sqrt(a + b * c + d),
             (a * b + c) ** 3 / (d * e + a * c + b)]
    names = iter(sp.numbered_symbols("w"))
    seen = {}
    for ex in exprs:
        lines = []
        out = codegen._split_nodes(ex, {a, b, c, d, e}, lambda: next(names), lines, seen)
        for s, sub in reversed(lines):
            out = out.xreplace({s: sub})
        assert sp.simplify(out - ex) == 0, ex


@pytest.mark.parametrize("variant", list(MODULES))
def test_equal_outputs_are_computed_once_and_copied(variant):
    """Every nonzero output position is either computed (_INDEX) or copied from an earlier computed one
    (_DUP_DST <- _DUP_SRC), never both."""
    _, dmod = MODULES[variant]
    index, dst, src = set(dmod._INDEX.tolist()), dmod._DUP_DST.tolist(), dmod._DUP_SRC.tolist()
    assert len(index) == dmod._INDEX.size == dmod._PACK.size // 8
    assert not index & set(dst) and len(set(dst)) == len(dst) and set(src) <= index
