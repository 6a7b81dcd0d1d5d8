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


def pytest_collection_modifyitems(config, items):
    """``@pytest.mark.extreme`` tests (long explorations) run only when ``-m`` names
    them (``pytest -m extreme``); every other selection, ``-m "not slow"`` included,
    skips them, so deselecting slow tests never turns the nightly set on."""
    if "extreme" in (config.getoption("markexpr") or ""):
        return
    skip = pytest.mark.skip(reason="extreme exploration: run with -m extreme")
    for item in items:
        if "extreme" in item.keywords:
            item.add_marker(skip)
