"""The derived symbolic models for the tests, each derived at most once per source tree (``derive.cache``).

The README's test command runs ``python -m derive --check-fast``, which derives one model
(``derive.__main__.FAST_CHECK_MODEL``) and leaves it in the cache; ``python -m derive [--check]`` leaves every
model there. :func:`model` returns a cached model, derives the fast-check model if it is missing (one model, not
ten), and skips a test that needs any other model that is not cached: ``.ci/run`` runs these tests again after
the full ``python -m derive --check``, with every model cached. ``RPCSYM_DERIVE_ALL=1`` derives whatever is missing
instead of skipping.
"""
from __future__ import annotations

import os

import pytest


def model(name: str):
    """The derived model ``name`` (see the module docstring)."""
    pytest.importorskip("sympy")
    import derive.cache
    from derive.__main__ import FAST_CHECK_MODEL

    if name != FAST_CHECK_MODEL and os.environ.get("RPCSYM_DERIVE_ALL") != "1" and \
            name not in derive.cache.cached_names():
        pytest.skip(f"model {name!r} is not in the derivation cache (python -m derive --check derives every model; "
                    f"RPCSYM_DERIVE_ALL=1 derives it here)")
    return derive.cache.model(name)
