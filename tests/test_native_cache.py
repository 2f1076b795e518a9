"""The kernel cache trusts nothing on disk (issue 23, items 1, 3, 6; generated/_native.py).

Small C programs of the kernels' calling convention stand in for the models' (fast to build); one test runs a
real model in a fresh process. Every check must happen before ``dlopen`` (a planted library's constructor
runs when it is loaded): the planted libraries here write a marker file from their constructor.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from rpcsym.generated import _native

CC = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
pytestmark = pytest.mark.skipif(not CC, reason="no C compiler")


def program(scale: float, size: int = 3) -> str:
    """A kernel of ``size`` outputs and 2 parameters: ``out[k] = scale * (k + 1) * p[0] + p[1]``."""
    return textwrap.dedent(f"""\
        void rpcsym_fused(long n, const double *p, double *out)
        {{
            for (long r = 0; r < n; ++r, p += 2, out += {size})
                for (int k = 0; k < {size}; ++k) out[k] = {scale!r} * (k + 1) * p[0] + p[1];
        }}
        """)


SOURCE = program(2.0)
P = np.array([[1.5, 0.25], [-2.0, 3.0]])
EXPECTED = 2.0 * np.arange(1, 4) * P[:, :1] + P[:, 1:]


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("RPCSYM_CACHE", str(folder))
    monkeypatch.setenv("RPCSYM_NATIVE", "1")
    monkeypatch.delenv("RPCSYM_CC_TIMEOUT", raising=False)
    monkeypatch.setattr(_native, "_NOTES", set())
    monkeypatch.setattr(_native, "_PRIVATE", [])
    return folder


def lib_of(folder: Path, source: str = SOURCE, model: str = "toy") -> Path:
    return folder / _native.library_name(model, source)


def evaluate(source: str = SOURCE, size: int = 3):
    native, error = _native.resolve("toy", source, 2, size)
    assert error is None, error
    return native(P)


def planted(tmp_path: Path, marker: Path) -> Path:
    """A library with the kernel's symbols whose constructor writes ``marker``."""
    c = tmp_path / "planted.c"
    c.write_text(_native.kernel_source(SOURCE, 2, 3) + textwrap.dedent(f"""\
        #include <stdio.h>
        __attribute__((constructor)) static void planted(void)
        {{
            FILE *f = fopen("{marker}", "w");
            if (f) {{ fputs("ran", f); fclose(f); }}
        }}
        """))
    so = tmp_path / "planted.so"
    subprocess.run([CC, *_native.FLAGS, "-o", str(so), str(c), "-lm"], check=True, capture_output=True)
    return so


def plant(so: Path, lib: Path) -> None:
    lib.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(so, lib)
    # a forged sidecar: the digest of the planted file
    Path(f"{lib}.sha256").write_text(hashlib.sha256(lib.read_bytes()).hexdigest() + "\n")


def test_build_then_load_from_the_cache(cache):
    assert np.array_equal(evaluate(), EXPECTED)
    lib = lib_of(cache)
    recorded = Path(f"{lib}.sha256").read_text().split()[0]
    assert recorded == hashlib.sha256(lib.read_bytes()).hexdigest()
    assert stat.S_IMODE(cache.stat().st_mode) & 0o022 == 0
    mtime = lib.stat().st_mtime_ns
    assert np.array_equal(evaluate(), EXPECTED)
    assert lib.stat().st_mtime_ns == mtime  # loaded, not rebuilt
    assert not list(cache.glob(_native.BUILD_PREFIX + "*"))


@pytest.mark.parametrize("how", ["group-writable folder", "other-writable folder", "foreign folder"])
def test_planted_library_in_a_shared_folder_is_never_loaded(cache, tmp_path, capsys, how):
    """Issue 23 item 1: a cache folder another user can write (or owns) is not used at all."""
    marker = tmp_path / "marker"
    plant(planted(tmp_path, marker), lib_of(cache))
    if how == "foreign folder":
        if os.getuid() != 0:
            pytest.skip("needs root to give the folder away")
        os.chown(cache, 12345, 12345)
    else:
        cache.chmod(0o770 if how.startswith("group") else 0o777)
    assert np.array_equal(evaluate(), EXPECTED)
    assert np.array_equal(evaluate(), EXPECTED)
    assert not marker.exists(), "the planted library was loaded"
    err = capsys.readouterr().err
    assert err.count("kernel cache not used") == 1, err  # said once
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("mode", [0o666, 0o646, 0o664])
def test_planted_writable_file_is_never_loaded(cache, tmp_path, mode):
    """A library writable by group or others (even with a matching digest) is rebuilt, not loaded."""
    marker = tmp_path / "marker"
    lib = lib_of(cache)
    cache.mkdir(mode=0o700)
    plant(planted(tmp_path, marker), lib)
    lib.chmod(mode)
    assert np.array_equal(evaluate(), EXPECTED)
    assert not marker.exists()
    assert stat.S_IMODE(lib.stat().st_mode) & 0o022 == 0


def test_link_in_the_cache_is_not_followed(cache, tmp_path):
    marker = tmp_path / "marker"
    so = planted(tmp_path, marker)
    cache.mkdir(mode=0o700)
    lib = lib_of(cache)
    lib.symlink_to(so)
    Path(f"{lib}.sha256").write_text(hashlib.sha256(so.read_bytes()).hexdigest() + "\n")
    assert np.array_equal(evaluate(), EXPECTED)
    assert not marker.exists() and not lib.is_symlink()


DAMAGES = {
    "truncated": lambda lib: lib.write_bytes(lib.read_bytes()[: lib.stat().st_size // 2]),
    "empty": lambda lib: lib.write_bytes(b""),
    "junk": lambda lib: lib.write_bytes(b"\x7fELF" + os.urandom(3000)),
    "no sidecar": lambda lib: Path(f"{lib}.sha256").unlink(),
    "junk sidecar": lambda lib: Path(f"{lib}.sha256").write_bytes(b"\xff\x00" * 40),
    "flipped byte": lambda lib: lib.write_bytes(bytes([lib.read_bytes()[0] ^ 1]) + lib.read_bytes()[1:]),
}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_damaged_library_is_rebuilt(cache, damage):
    """Issue 23 item 3: a truncated/empty/junk file or a bad digest rebuilds (same answer), never crashes."""
    evaluate()
    lib = lib_of(cache)
    DAMAGES[damage](lib)
    assert np.array_equal(evaluate(), EXPECTED)
    assert Path(f"{lib}.sha256").read_text().split()[0] == hashlib.sha256(lib.read_bytes()).hexdigest()


def test_swapped_library_and_digest_are_rebuilt(cache):
    """The library (and its digest) of another program under this name: its exported identity differs."""
    other = program(7.0, size=5)
    native, error = _native.resolve("other", other, 2, 5)
    assert error is None
    shutil.copyfile(lib_of(cache, other, "other"), lib_of(cache))
    shutil.copyfile(f"{lib_of(cache, other, 'other')}.sha256", f"{lib_of(cache)}.sha256")
    assert np.array_equal(evaluate(), EXPECTED)
    # a same-size program of other values is told apart too (by the source hash)
    shutil.copyfile(lib_of(cache), lib_of(cache, program(2.5), "toy"))
    shutil.copyfile(f"{lib_of(cache)}.sha256", f"{lib_of(cache, program(2.5), 'toy')}.sha256")
    assert np.allclose(evaluate(program(2.5)), 2.5 / 2.0 * (EXPECTED - P[:, 1:]) + P[:, 1:])


def fake_cc(tmp_path: Path, body: str) -> str:
    path = tmp_path / "fake-cc"
    path.write_text("#!/bin/sh\n" + body)
    path.chmod(0o755)
    return str(path)


def test_compiler_writing_garbage_never_poisons_the_cache(cache, tmp_path, monkeypatch):
    """Issue 23 item 3: a compiler that writes junk gives the Python kernel (with why), publishes nothing;
    the next run with a real compiler builds."""
    monkeypatch.setenv("CC", fake_cc(tmp_path, 'while [ "$1" != "-o" ]; do shift; done\n'
                                               'head -c 5000 /dev/urandom > "$2"\n'))
    native, error = _native.resolve("toy", SOURCE, 2, 3)
    assert native is None and error
    assert not lib_of(cache).exists() and not list(cache.glob(_native.BUILD_PREFIX + "*"))
    monkeypatch.setenv("CC", CC)
    assert np.array_equal(evaluate(), EXPECTED)


def test_hung_compiler_is_bounded_and_its_group_killed(cache, tmp_path, monkeypatch):
    """Issue 23 item 6: the build stops after RPCSYM_CC_TIMEOUT, the compiler's children die, nothing is left."""
    pids = tmp_path / "pids"
    monkeypatch.setenv("CC", fake_cc(tmp_path, f"sleep 300 &\necho $! > {pids}\nsleep 300\n"))
    monkeypatch.setenv("RPCSYM_CC_TIMEOUT", "1")
    native, error = _native.resolve("toy", SOURCE, 2, 3)
    assert native is None and "RPCSYM_CC_TIMEOUT" in error
    child = int(pids.read_text())
    state = Path(f"/proc/{child}/stat")

    def gone():
        try:
            return state.read_text().split(")")[-1].split()[0] in ("Z", "X")
        except OSError:
            return True

    for _ in range(500):  # SIGKILL is delivered asynchronously: wait (up to 10 s) for the child to end
        if gone():
            break
        time.sleep(0.02)
    assert gone(), "the compiler's child still runs"
    assert not list(cache.glob(_native.BUILD_PREFIX + "*"))


@pytest.mark.parametrize("value", ["0", "-3", "nan", "soon"])
def test_bad_compiler_timeout_is_named(cache, monkeypatch, value):
    monkeypatch.setenv("RPCSYM_CC_TIMEOUT", value)
    native, error = _native.resolve("toy", SOURCE, 2, 3)
    assert native is None and "RPCSYM_CC_TIMEOUT" in error


def test_build_folder_of_a_killed_builder_is_removed(cache):
    """Issue 23 item 6: SIGKILL during a build leaves its folder; the next build removes it."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()  # a pid that no longer runs
    cache.mkdir(mode=0o700)
    stale = cache / f"{_native.BUILD_PREFIX}{proc.pid}-abc"
    stale.mkdir()
    (stale / "kernel.c").write_text("int x;")
    mine = cache / f"{_native.BUILD_PREFIX}{os.getpid()}-live"
    mine.mkdir()
    evaluate()
    assert not stale.exists() and mine.exists()


@pytest.mark.parametrize("home", ["", "relative/home"])
def test_empty_home_does_not_put_the_cache_at_the_root(monkeypatch, home):
    """Issue 23 item 14: HOME="" gave /.cache/rpcsym."""
    monkeypatch.delenv("RPCSYM_CACHE", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", home)
    folder = _native.cache_folder()
    assert folder.is_absolute() and folder != Path("/.cache/rpcsym") and folder.name == "rpcsym"
    import pwd

    assert folder == Path(pwd.getpwuid(os.getuid()).pw_dir) / ".cache" / "rpcsym"


def test_real_model_with_a_truncated_cached_kernel(tmp_path):
    """The issue's reproducer on a real model in a fresh process: a truncated kernel gave SIGBUS; now it is
    rebuilt and the values equal the Python kernel's."""
    code = ("import numpy as np, rpcsym\n"
            "from rpcsym.generated import rigid_derivatives as d\n"
            "p = rpcsym.bo105().vector(d.PARAMETERS)\n"
            "a = d.matrices_and_derivatives(p)\n"
            "b = d.matrices_and_derivatives(p, kernel='python')\n"
            "assert d.KERNEL == 'native', d.NATIVE_ERROR\n"
            "assert all(np.allclose(x, y, rtol=1e-14, atol=0) for x, y in zip(a[0] + a[1], b[0] + b[1]))\n")
    env = dict(os.environ, RPCSYM_CACHE=str(tmp_path / "cache"), RPCSYM_NATIVE="1")
    subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True)
    (lib,) = (tmp_path / "cache").glob("rigid-*.so")
    lib.write_bytes(lib.read_bytes()[:4096])
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert lib.stat().st_size > 4096
