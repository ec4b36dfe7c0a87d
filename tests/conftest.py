"""Shared pytest set-up: deterministic hypothesis runs; say up front whether the browser test
will run."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest
from hypothesis import settings

# Property tests draw the same examples on every run (CI must not be flaky); no example
# database is written into the checkout. A test's own @settings overrides the rest.
settings.register_profile("book", derandomize=True, database=None, deadline=None)
settings.load_profile("book")


def pytest_report_header(config):
    chromium = os.environ.get("CHROMIUM", "/usr/bin/chromium")
    have_pw = importlib.util.find_spec("playwright") is not None
    have_chromium = Path(chromium).exists()
    if have_pw and have_chromium:
        return f"browser test: enabled (Chromium at {chromium})"
    missing = []
    if not have_chromium:
        missing.append(f"Chromium at {chromium} (`apt-get install chromium`)")
    if not have_pw:
        missing.append("Playwright (`pip install playwright`)")
    verdict = (
        "FAILS (CI=true)"
        if os.environ.get("CI", "").lower() in {"1", "true", "yes"}
        else ("SKIPPED")
    )
    return f"browser test: {verdict}, missing " + " and ".join(missing)


@pytest.fixture
def figures_closed_no_show(monkeypatch):
    """For tests of plotting functions: calling ``plt.show`` fails the test (a plotting
    function returns its figure and leaves showing it to the caller); every figure is closed
    afterwards."""
    import matplotlib.pyplot as plt

    def no_show(*args, **kwargs):
        raise AssertionError("plotting functions must not call plt.show")

    monkeypatch.setattr(plt, "show", no_show)
    yield
    plt.close("all")
