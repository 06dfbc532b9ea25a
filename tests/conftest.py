"""Shared test machinery: the ``needs_ngsolve`` marker and the figures the plot functions write.

``@pytest.mark.needs_ngsolve`` marks a test that runs the finite-element simulation (NGSolve,
``pip install growshell[fem]``); without NGSolve it is skipped, and the tests beside it that
need no NGSolve still run.  Case texts shared by several test files are in ``case_texts.py``.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

HAVE_NGSOLVE = importlib.util.find_spec("ngsolve") is not None
NGSOLVE_MISSING = "needs NGSolve (pip install growshell[fem])"


def pytest_configure(config):
    config.addinivalue_line("markers", f"needs_ngsolve: the test runs NGSolve; skipped without it ({NGSOLVE_MISSING})")


def pytest_collection_modifyitems(config, items):
    if HAVE_NGSOLVE:
        return
    skip = pytest.mark.skip(reason=NGSOLVE_MISSING)
    for item in items:
        if item.get_closest_marker("needs_ngsolve") is not None:
            item.add_marker(skip)


@pytest.fixture
def saved_figures(monkeypatch):
    """The matplotlib Figures written by the code under test: file name -> Figure, in order.

    Every ``Figure.savefig`` still writes its file; :func:`growshell.plot.figures.save_figure`'s
    release of the artists after writing (``fig.clear()``) is skipped for the recorded figures,
    so that a test can read what was drawn: axes, titles, labels, colour bars, data.
    """
    from matplotlib.figure import Figure

    kept = {}
    savefig = Figure.savefig

    def record(fig, fname, *args, **kwargs):
        kept[Path(fname).name if isinstance(fname, (str, os.PathLike)) else repr(fname)] = fig
        fig.clear = lambda *a, **k: None  # an instance attribute: this figure only
        return savefig(fig, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", record)
    return kept
