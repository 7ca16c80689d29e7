"""Shared test helpers: the real data folder and optional native components."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
IN_CI = os.environ.get("CI") == "true"


def need(reason: str) -> None:
    """Skip with ``reason``, except in CI, where everything must run: there it fails."""
    if IN_CI:
        pytest.fail(f"required in CI: {reason}")
    pytest.skip(reason)


def data_file(relative: str) -> Path:
    """Path of a file of ``../shared/data``; skips (fails in CI) when it is absent."""
    path = DATA / relative
    if not path.exists():
        need(f"real data {relative} not found under {DATA} (a fresh clone has no ../shared)")
    return path


@pytest.fixture(scope="session")
def pyoctomap():  # type: ignore[no-untyped-def]
    """The OctoMap C++ library through its Python bindings."""
    try:
        import pyoctomap as module
    except ImportError:
        need("pyoctomap (the OctoMap C++ library's bindings) is not installed")
    return module
