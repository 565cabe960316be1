"""The picture of a sensitivity analysis: the first-order and total Sobol' indices of every
uncertain input (:func:`penrisk.campaign.sensitivity.sobol_sensitivity`).

One panel per output (depth, payload peak g, success): a pair of bars per input, first
order and total, with their 95 % bootstrap intervals where the analysis has them.

Drawn on matplotlib's Agg canvas (no pyplot, no backend change); the Figure is returned,
and a PNG is written only when a path is given.
"""

from __future__ import annotations

import numpy as np

from penrisk.plotting.figures import new_figure, save_figure


def plot_sensitivity(result, path=None, title: str | None = None):
    """Bars of the first-order and total indices, one panel per output.

    Parameters
    ----------
    result : a :class:`~penrisk.campaign.sensitivity.SensitivityResult`
    path : write the figure there as a PNG (atomically); None: only return it
    title : the figure's title (default: the terrain, the design and the sample size)

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = result.input_names
    k = len(result.outputs)
    fig = new_figure(max(6.0, 0.55 * len(names) + 2.5), 2.6 * k + 1.2)
    axes = fig.subplots(k, 1, sharex=True, squeeze=False)[:, 0]
    x = np.arange(len(names))
    w = 0.38
    for j, (ax, out) in enumerate(zip(axes, result.outputs)):
        if result.constant(j):
            ax.text(0.5, 0.5, f"{out} is constant: indices undefined", transform=ax.transAxes,
                    ha="center", va="center")
        else:
            for off, vals, ci, label in ((-w / 2, result.first_order[j], result.first_ci, "first order"),
                                         (w / 2, result.total_order[j], result.total_ci, "total")):
                yerr = None
                if ci is not None:
                    yerr = np.abs(np.stack([vals - ci[j, :, 0], ci[j, :, 1] - vals]))
                    yerr = np.where(np.isfinite(yerr), yerr, 0.0)
                ax.bar(x + off, vals, w, yerr=yerr, capsize=2, label=label)
            ax.legend(fontsize=8, loc="upper right")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylabel(f"{out}\nSobol' index")
        ax.set_ylim(-0.1, 1.1)
        ax.grid(axis="y", alpha=0.3)
    axes[-1].set_xticks(x)
    axes[-1].set_xticklabels(names, rotation=45, ha="right", fontsize=8)
    design = ", ".join(f"{kk} = {v:g}" for kk, v in result.design.items())
    fig.suptitle(title or f"Sobol' indices, terrain {result.terrain}" +
                 (f" ({design})" if design else "") +
                 f", n = {result.n} ({result.evaluations} impacts)", fontsize=10)
    save_figure(fig, path)
    return fig


__all__ = ["plot_sensitivity"]
