"""The picture of the loop: the error along a forward selection, from the starting model to
each added effect (:func:`penrisk.calibration.forward.forward_selection`).

Three panels: the score (weighted RMS of residual/sigma; 1 = the measurement noise) and
its cross-validated value along the path; the RMSE of every measured quantity along the
path, relative to the start; and each test's normalised residuals before and after.

Drawn on matplotlib's Agg canvas (no pyplot, no backend change); the Figure is returned,
and a PNG is written only when a path is given.
"""

from __future__ import annotations

import math

import numpy as np

from penrisk.plotting.figures import new_figure, save_figure

_QUANTITY_LABELS = {"depth_m": "depth", "payload_peak_g": "payload peak", "nose_peak_g":
                    "nose peak", "crush_mm": "crush", "series_payload_g": "payload trace",
                    "series_nose_g": "nose trace", "series_depth_m": "depth trace"}
_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#7f7f7f")


def plot_loop(forward, path=None, title: str | None = None):
    """The error along the forward path and the per-test residuals before and after.

    Parameters
    ----------
    forward : a :class:`~penrisk.calibration.forward.ForwardResult`
    path : write the figure there as a PNG (atomically); None: only return it
    title : the figure's title (default: the campaign and the selected model)

    Returns
    -------
    matplotlib.figure.Figure
    """
    steps = forward.path
    labels = ["start" if p["added"] is None else f"+ {p['added']}" for p in steps]
    if not steps[0]["effects"]:
        labels[0] = "baseline"
    x = np.arange(len(steps))
    fig = new_figure(13.5, 4.2)
    ax_s, ax_r, ax_t = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1, 1, 1.5]})

    ax_s.plot(x, [p["score"] for p in steps], "o-", color=_COLOURS[0], label="fitted")
    ax_s.plot(x, [p["score_cv"] for p in steps], "s--", color=_COLOURS[1],
              label="cross-validated")
    ax_s.axhline(1.0, color="0.5", lw=0.8, ls=":", label="noise level")
    from matplotlib.ticker import NullFormatter, ScalarFormatter
    ax_s.set_yscale("log")
    ax_s.yaxis.set_major_formatter(ScalarFormatter())
    ax_s.yaxis.set_minor_formatter(NullFormatter())
    ax_s.set_xticks(x, labels, rotation=20)
    ax_s.set_ylabel("score (RMS residual / sigma)")
    ax_s.set_title("score along the path")
    ax_s.legend(fontsize=8)

    quantities = [q for q in steps[0]["rmse"] if all(q in p["rmse"] for p in steps)]
    for k, q in enumerate(quantities):
        first = steps[0]["rmse"][q]
        if not (first and math.isfinite(first)):
            continue
        rel = [p["rmse"][q] / first for p in steps]
        ax_r.plot(x, rel, "o-", color=_COLOURS[k % len(_COLOURS)],
                  label=f"{_QUANTITY_LABELS.get(q, q)} ({first:.3g} -> {steps[-1]['rmse'][q]:.3g})")
    ax_r.set_yscale("log")
    ax_r.set_xticks(x, labels, rotation=20)
    ax_r.set_ylabel("RMSE relative to the start")
    ax_r.set_title("RMSE per measured quantity")
    ax_r.legend(fontsize=7)

    before, after = forward.calibrations[0], forward.calibrations[-1]
    ids = [t["test_id"] for t in before.tests]
    qs = [q for q in quantities if not q.startswith("series")][:3]
    width = 0.8 / max(1, 2 * len(qs))
    for k, q in enumerate(qs):
        for j, (res, alpha, tag) in enumerate(((before, 0.45, steps[0]["model"]),
                                               (after, 1.0, steps[-1]["model"]))):
            vals = [t["normalized"].get(q, math.nan) for t in res.tests]
            pos = np.arange(len(ids)) + (2 * k + j - len(qs) + 0.5) * width
            ax_t.bar(pos, vals, width=width, color=_COLOURS[k % len(_COLOURS)], alpha=alpha,
                     label=f"{_QUANTITY_LABELS.get(q, q)}: {tag}")
    ax_t.axhspan(-1, 1, color="0.92", zorder=0)
    ax_t.axhline(0, color="0.4", lw=0.8)
    ax_t.set_xticks(np.arange(len(ids)), ids, rotation=90, fontsize=7)
    ax_t.set_ylabel("residual / sigma (predicted - measured)")
    ax_t.set_title(f"per test: {steps[0]['model']} (pale) and {steps[-1]['model']}")
    ax_t.legend(fontsize=7, ncol=2)
    fig.suptitle(title or f"{before.campaign_name}: from {steps[0]['model']} to "
                          f"{steps[-1]['model']}")
    save_figure(fig, path)
    return fig


__all__ = ["plot_loop"]
