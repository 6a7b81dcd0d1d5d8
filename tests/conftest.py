"""Shared fixtures: the reference data folder and random directions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data``; tests that need it skip, saying why, where it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"reference data folder {SHARED_DATA} is absent (it lives beside the checkout)")
    return SHARED_DATA


def random_hemisphere(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` directions uniform on the upper hemisphere (z >= 0)."""
    v = rng.normal(size=(n, 3))
    v[:, 2] = np.abs(v[:, 2])
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


# Hypothesis profiles (docs/models.md, "Testing"):
# - "ci": derandomised (a fixed example sequence), loaded when $CI is set: a red CI
#   run is reproducible and a green one does not hinge on a lucky draw;
# - "free": random exploration with the failing example printed for replay
#   (HYPOTHESIS_PROFILE=free); the default outside CI explores as well.
# HYPOTHESIS_PROFILE names the profile explicitly and wins over $CI.
import os  # noqa: E402

from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("free", derandomize=False, print_blob=True)
_profile = os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI") else None)
if _profile:
    settings.load_profile(_profile)


#: markers of the on-request sets and why they are skipped by default
ON_REQUEST = {"extreme": "extreme exploration: run with -m extreme",
              "fuzz": "the >= 10 000-case fuzz corpus: run with -m fuzz"}


def pytest_collection_modifyitems(config, items):
    """``@pytest.mark.extreme`` (long explorations) and ``@pytest.mark.fuzz`` (the large
    fuzz corpus) run only when ``-m`` names them (``pytest -m fuzz``); every other
    selection, ``-m "not slow"`` included, skips them, so deselecting slow tests never
    turns the nightly sets on."""
    expr = config.getoption("markexpr") or ""
    for marker, reason in ON_REQUEST.items():
        if marker in expr:
            continue
        skip = pytest.mark.skip(reason=reason)
        for item in items:
            if item.get_closest_marker(marker) is not None:
                item.add_marker(skip)
