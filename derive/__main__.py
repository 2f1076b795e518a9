"""``python -m derive [--check] [--out DIR]``: derive the model and (re)generate ``generated/``.

``--check`` regenerates into memory and exits 1 naming every stale or missing file (CI runs it).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .assemble import VARIANTS, build
from .codegen import ROOT, generate_derivatives, generate_entries, generate_matrices

PINNED_SYMPY = "1.14.0"


def render_all(verbose: bool = True) -> dict[str, str]:
    """Every generated file: relative path -> text."""
    files = {}
    models = []
    for variant in VARIANTS:
        t0 = time.perf_counter()
        model = build(variant, verbose=verbose)
        models.append(model)
        files[f"generated/{variant}.py"] = generate_matrices(model)
        files[f"generated/{variant}_derivatives.py"] = generate_derivatives(model)
        if verbose:
            print(f"  {variant}: generated in {time.perf_counter() - t0:.1f} s", flush=True)
    files["generated/entries.md"] = generate_entries(models)
    return files


def main(argv=None) -> int:
    import sympy

    parser = argparse.ArgumentParser(prog="python -m derive", description=__doc__)
    parser.add_argument("--check", action="store_true", help="exit 1 if generated/ is stale")
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)
    if sympy.__version__ != PINNED_SYMPY:
        print(f"derive: sympy {PINNED_SYMPY} is pinned for regeneration, found {sympy.__version__}",
              file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    files = render_all(verbose=not args.quiet)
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
