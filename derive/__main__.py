"""``python -m derive [--check] [--out DIR]``: derive the model and (re)generate ``generated/``.

``--check`` regenerates into memory and exits 1 naming every stale or missing file (CI runs it).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import multiprocessing

from .assemble import VARIANTS, build, loads
from .codegen import ROOT, entries_header, entries_section, generate_derivatives, generate_matrices

PINNED_SYMPY = "1.14.0"


def _render_variant(variant: str, verbose: bool) -> tuple[str, dict[str, str], list[str]]:
    t0 = time.perf_counter()
    model = build(variant, verbose=verbose)
    files = {f"generated/{variant}.py": generate_matrices(model),
             f"generated/{variant}_derivatives.py": generate_derivatives(model)}
    if verbose:
        print(f"  {variant}: built and generated in {time.perf_counter() - t0:.1f} s", flush=True)
    return variant, files, entries_section(model)


def render_all(verbose: bool = True, parallel: bool = True) -> dict[str, str]:
    """Every generated file: relative path -> text.

    The blade loads are derived once; the two variants are then assembled and generated in two forked
    processes where the platform allows it (the output does not depend on how it was computed).
    """
    t0 = time.perf_counter()
    loads()
    if verbose:
        print(f"  blade loads derived in {time.perf_counter() - t0:.1f} s", flush=True)
    results = None
    if parallel and "fork" in multiprocessing.get_all_start_methods():
        with multiprocessing.get_context("fork").Pool(len(VARIANTS)) as pool:
            results = pool.starmap(_render_variant, [(v, verbose) for v in VARIANTS])
    else:
        results = [_render_variant(v, verbose) for v in VARIANTS]
    files: dict[str, str] = {}
    lines = entries_header()
    for variant, vfiles, section in sorted(results, key=lambda r: VARIANTS.index(r[0])):
        files.update(vfiles)
        lines += section
    files["generated/entries.md"] = "\n".join(lines) + "\n"
    return files


def main(argv=None) -> int:
    import sympy

    parser = argparse.ArgumentParser(prog="python -m derive", description=__doc__)
    parser.add_argument("--check", action="store_true", help="exit 1 if generated/ is stale")
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument("--serial", action="store_true", help="do not fork one process per variant")
    args = parser.parse_args(argv)
    if sympy.__version__ != PINNED_SYMPY:
        print(f"derive: sympy {PINNED_SYMPY} is pinned for regeneration, found {sympy.__version__}",
              file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    files = render_all(verbose=not args.quiet, parallel=not args.serial)
    stale = []
    for rel, text in files.items():
        path = ROOT / rel
        current = path.read_text(encoding="utf-8") if path.exists() else None
        if current != text:
            stale.append(rel)
            if not args.check:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(text, encoding="utf-8")
    dt = time.perf_counter() - t0
    if args.check:
        if stale:
            for rel in stale:
                print(f"derive --check: stale generated file: {rel} (run `python -m derive`)", file=sys.stderr)
            return 1
        print(f"derive --check: generated/ is up to date ({len(files)} files, {dt:.1f} s)")
        return 0
    print(f"derive: wrote {len(stale)} of {len(files)} files in {dt:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
