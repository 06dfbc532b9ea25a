"""The history of a growth compensation: shape error and gradient norm per iteration."""

from __future__ import annotations

import math
from pathlib import Path

from growshell.plot.figures import new_figure, save_figure

__all__ = ["plot_compensation"]


def plot_compensation(path, summary: dict, title: str = "") -> Path:
    """Shape error (RMS and max, of the bbox diagonal) and gradient norm against the iteration,
    with the stopping tolerance; ``summary`` is ``compensation.json``."""
    history = summary["history"]
    its = [h["iteration"] for h in history]
    fig = new_figure(7.5, 3.4)
    ax, ax2 = fig.subplots(1, 2)
    ax.semilogy(its, [h["rms"] for h in history], "o-", label="RMS")
    ax.semilogy(its, [h["max"] for h in history], "s--", label="max")
    ax.axhline(summary["tolerance"], color="0.5", lw=0.8, ls=":", label="tolerance")
    ax.set_xlabel("iteration")
    ax.set_ylabel("shape error / bbox diagonal")
    ax.legend(fontsize=8)
    grads = [(h["iteration"], h["gradient_norm"]) for h in history if math.isfinite(h["gradient_norm"])]
    if grads:
        ax2.semilogy(*zip(*grads), "o-", color="C2")
    ax2.set_xlabel("iteration")
    ax2.set_ylabel("|J^T r|")
    for a in (ax, ax2):
        a.xaxis.get_major_locator().set_params(integer=True)
    fig.suptitle((title + ": " if title else "") + f"growth compensation ({summary['reason']})", fontsize=9)
    return save_figure(fig, path)
