"""Pictures of a calibration (:func:`penrisk.calibration.calibrate`) and of a diagnosis
(:func:`penrisk.calibration.diagnose`).

Drawn on matplotlib's Agg canvas (no pyplot, no backend change); each function returns the
:class:`matplotlib.figure.Figure`, and writes a PNG (atomically) only when given a path.
"""

from __future__ import annotations

import math

import numpy as np

from penrisk.compare import QUANTITIES
from penrisk.plotting.figures import new_figure, save_figure

_DPI = 100


def _test_scores(res, which):
    out = []
    for t in res.tests:
        v = t.get(which)
        out.append(math.nan if v is None else float(v))
    return np.array(out)


def _initial_scores(res):
    ev = res.evaluator
    r = res.residual_vector_initial
    loss = ev.test_loss(r)
    w = ev.test_weight
    return np.where(w > 0, np.sqrt(loss / np.where(w > 0, w, 1.0)), np.nan)


def plot_calibration(result, path=None, title: str | None = None):
    """Per-test scores at the start, fitted and held out; the fitted normalised residuals
    per summary quantity; the fitted parameters relative to their start, with error bars.

    Parameters
    ----------
    result : a :class:`~penrisk.calibration.CalibrationResult`
    path : write the figure there as a PNG (atomically); None: only return it
    title : the figure's title (default: the campaign, the model and the scores)

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(15, 4.8)
    ax1, ax2, ax3 = fig.subplots(1, 3, width_ratios=[1.3, 1.3, 1.0])
    ids = [t["test_id"] for t in result.tests]
    x = np.arange(len(ids))
    w = 0.27
    s0, s1, s2 = _initial_scores(result), _test_scores(result, "score"), _test_scores(result, "score_cv")
    ax1.bar(x - w, s0, w, label=f"start ({result.score_initial:.3g})", color="0.7")
    ax1.bar(x, s1, w, label=f"fitted ({result.score:.3g})", color="C0")
    if np.isfinite(s2).any():
        ax1.bar(x + w, s2, w, label=f"held out, {result.cv} ({result.score_cv:.3g})", color="C1")
    ax1.axhline(1.0, color="k", lw=0.8, ls="--")
    ax1.set_yscale("log")
    ax1.set_xticks(x, ids, rotation=90, fontsize=7)
    ax1.set_ylabel("RMS residual / sigma per test")
    ax1.set_title("per-test score (1 = noise level)", fontsize=10)
    ax1.legend(fontsize=8)

    markers = {"depth_m": "o", "payload_peak_g": "s", "nose_peak_g": "^", "crush_mm": "D"}
    for k, q in enumerate(QUANTITIES):
        vals = np.array([t["normalized"].get(q, math.nan) for t in result.tests], dtype=float)
        if np.isfinite(vals).any():
            ax2.plot(x + (k - 1.5) * 0.1, vals, markers[q], ms=5, ls="", label=q)
    for q in ("series_payload_g", "series_nose_g", "series_depth_m"):
        vals = np.array([t["normalized"].get(q, math.nan) for t in result.tests], dtype=float)
        if np.isfinite(vals).any():
            ax2.plot(x, vals, "_", ms=9, mew=2, ls="", label=f"{q} (RMS)")
    ax2.axhspan(-1, 1, color="0.9", zorder=0)
    ax2.axhline(0, color="k", lw=0.8)
    ax2.set_xticks(x, ids, rotation=90, fontsize=7)
    ax2.set_ylabel("fitted residual / sigma")
    ax2.set_title("fitted residuals (predicted - measured) / sigma", fontsize=10)
    ax2.legend(fontsize=7, ncols=2)

    names = result.param_names
    y = np.arange(len(names))
    ratio = np.array([result.params[n]["value"] / result.params[n]["initial"]
                      if result.params[n]["initial"] not in (0.0,) else math.nan for n in names])
    err = np.array([result.params[n]["stderr"] / result.params[n]["initial"]
                    if result.params[n]["initial"] not in (0.0,) else math.nan for n in names])
    ax3.errorbar(ratio, y, xerr=np.where(np.isfinite(err), err, 0), fmt="o", capsize=3)
    ax3.axvline(1.0, color="k", lw=0.8, ls="--")
    ax3.set_yticks(y, names, fontsize=8)
    ax3.invert_yaxis()
    ax3.set_xlabel("fitted / start value (+- 1 stderr)")
    if np.nanmax(ratio) / max(np.nanmin(ratio), 1e-300) > 20:
        ax3.set_xscale("log")
    for yi, n in zip(y, names):
        p = result.params[n]
        ax3.annotate(f"{p['value']:.4g}", (ratio[yi], yi), xytext=(4, 4),
                     textcoords="offset points", fontsize=7)
    ax3.set_title("fitted parameters", fontsize=10)
    fig.suptitle(title or f"calibrate {result.campaign_name}: model {result.model_name}, "
                 f"score {result.score_initial:.3g} -> {result.score:.3g} (cross-validated "
                 f"{result.score_cv:.3g})", fontsize=11)
    save_figure(fig, path, dpi=_DPI)
    return fig


CURVES_SHOWN = 8
"""At most this many tests' force-penetration curves are drawn (spread over v0)."""


def _no_profile(ax, prof, what):
    import textwrap
    reason = prof.get("reason", "not computed") if prof else "not computed"
    ax.text(0.5, 0.5, "\n".join(textwrap.wrap(f"no {what}: {reason}", 45)),
            transform=ax.transAxes, ha="center", va="center", color="0.4", fontsize=8)
    ax.set_xticks([])
    ax.set_yticks([])


def _plot_curves(ax, prof):
    """Force-penetration curves: measured (solid) and the calibrated model's (dashed)."""
    curves = sorted(prof["curves"], key=lambda c: c["v0_mps"])
    if len(curves) > CURVES_SHOWN:
        pick = np.unique(np.round(np.linspace(0, len(curves) - 1, CURVES_SHOWN)).astype(int))
        curves = [curves[k] for k in pick]
    for k, c in enumerate(curves):
        col = f"C{k % 10}"
        ax.plot(c["measured"]["depth_m"], np.asarray(c["measured"]["force_N"]) / 1e3, "-",
                color=col, lw=1.0, label=f"{c['test_id']} ({c['v0_mps']:.3g} m/s)")
        ax.plot(c["predicted"]["depth_m"], np.asarray(c["predicted"]["force_N"]) / 1e3, "--",
                color=col, lw=1.0)
    ax.plot([], [], "-", color="k", lw=1.0, label="measured")
    ax.plot([], [], "--", color="k", lw=1.0, label="calibrated model")
    ax.set_xlabel("penetration depth [m]")
    ax.set_ylabel("soil force [kN]")
    ax.legend(fontsize=6, ncols=2)
    ax.set_title("force-penetration curves (solid measured, dashed model)", fontsize=10)


def _plot_profile(ax, block, key, xlabel, title):
    """A residual-force profile: as calibrated (grey) and after the soil refit (red),
    with one-SE error bars (between tests and the coefficients', in quadrature); filled
    markers are significant bins."""
    x = np.asarray(block[key], dtype=float)
    unit = key.split("_")[-1]
    width = float(block[f"{key.rsplit('_', 1)[0]}_hi_{unit}"][0]
                  - block[f"{key.rsplit('_', 1)[0]}_lo_{unit}"][0])
    for fk, sek, sck, sigk, col, lab, dx in (
            ("force_N", "force_se_N", "force_se_coefficients_N", "significant", "0.55",
             "as calibrated", -0.12),
            ("force_after_soil_refit_N", "force_after_soil_refit_se_N",
             "force_after_soil_refit_se_coefficients_N", "significant_after_soil_refit", "C3",
             "after the soil refit", 0.12)):
        f = np.asarray(block[fk], dtype=float) / 1e3
        se = np.hypot(np.asarray(block[sek], dtype=float),
                      np.asarray(block[sck], dtype=float)) / 1e3
        sig = np.asarray(block[sigk], dtype=bool)
        xs = x + dx * width
        ax.errorbar(xs, f, yerr=np.where(np.isfinite(se), se, 0.0), fmt="none", ecolor=col,
                    capsize=2, lw=0.8)
        ax.plot(xs[~sig], f[~sig], "o", mfc="white", mec=col, ms=4)
        ax.plot(xs[sig], f[sig], "o", color=col, ms=5, label=lab)
        ax.plot([], [], "o", mfc="white", mec=col, ms=4, label=f"{lab} (not significant)")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("missing soil force [kN] (+: more resistance)")
    ax.legend(fontsize=6)
    ax.set_title(title, fontsize=10)


def plot_diagnosis(diag, path=None, title: str | None = None):
    """The baseline's depth residual against v0 and depth per soil, its residuals over time
    within the traces, the candidates ranked by cross-validated score (significant ones
    filled), the residual-force terms, and per-test scores of the baseline and the best
    candidate; below, the force-penetration curves measured and predicted, and the
    residual-force profiles by depth and by velocity with their standard errors.

    Parameters
    ----------
    diag : a :class:`~penrisk.calibration.DiagnoseResult`
    path : write the figure there as a PNG (atomically); None: only return it
    title : the figure's title (default: the campaign and the verdict)

    Returns
    -------
    matplotlib.figure.Figure
    """
    from penrisk.core.layout import O_DEPTH
    base = diag.baseline
    fig = new_figure(16, 13)
    axes = fig.subplots(3, 3)
    ds = base.evaluator.ds
    soils = list(dict.fromkeys(str(s) for s in ds["soil"].values))
    colours = {s: f"C{k % 10}" for k, s in enumerate(soils)}
    norm = np.array([t["normalized"].get("depth_m", math.nan) for t in base.tests], dtype=float)
    v0 = np.asarray(ds["v0_mps"].values, dtype=float)
    depth = np.asarray(base.outputs[:, O_DEPTH], dtype=float)
    soil = np.array([str(s) for s in ds["soil"].values])
    for ax, xv, xl in ((axes[0, 0], v0, "impact velocity v0 [m/s]"),
                       (axes[0, 1], depth, "predicted depth [m]")):
        for s in soils:
            sel = (soil == s) & np.isfinite(norm)
            ax.plot(xv[sel], norm[sel], "o", color=colours[s], label=s)
        ax.axhspan(-1, 1, color="0.9", zorder=0)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xlabel(xl)
        ax.set_ylabel("baseline depth residual / sigma")
        ax.legend(fontsize=8, title="soil", title_fontsize=8)
        if not np.isfinite(norm).any():
            ax.text(0.5, 0.5, "no depth measured", transform=ax.transAxes, ha="center")
    axes[0, 0].set_title("depth residual (predicted - measured) vs v0", fontsize=10)
    axes[0, 1].set_title("depth residual vs depth", fontsize=10)

    ax = axes[0, 2]
    tt = diag.trends.get("time", {})
    if tt:
        xk = np.arange(3)
        for k, (q, d) in enumerate(tt.items()):
            ax.bar(xk + (k - 1) * 0.25, d["mean"], 0.25, label=q)
        ax.set_xticks(xk, ["early", "middle", "late"])
        ax.axhline(0, color="k", lw=0.8)
        ax.legend(fontsize=8)
        ax.set_ylabel("mean residual / sigma")
    else:
        ax.text(0.5, 0.5, "no time series", transform=ax.transAxes, ha="center", color="0.4")
    ax.set_title("baseline residual within the traces", fontsize=10)

    ax = axes[1, 0]
    names = ["baseline"] + [c.effect for c in diag.candidates]
    scores = [base.score_cv] + [c.score_cv for c in diag.candidates]
    colors = ["0.6"] + ["C2" if c.significant else "C7" for c in diag.candidates]
    y = np.arange(len(names))
    ax.barh(y, scores, color=colors)
    ax.axvline(base.score_cv, color="0.4", lw=0.8, ls="--")
    ax.axvline(1.0, color="k", lw=0.8, ls=":")
    ax.set_yticks(y, names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel(f"cross-validated score ({diag.cv}; 1 = noise level)")
    ax.set_title("candidates (green: significant)", fontsize=10)

    ax = axes[1, 1]
    terms = diag.residual_terms.get("terms", [])
    if terms:
        ax.barh(np.arange(len(terms)), [t["importance"] for t in terms],
                color=["C3" if t["coefficient"] > 0 else "C0" for t in terms])
        ax.set_yticks(np.arange(len(terms)), [t["term"] for t in terms])
        ax.invert_yaxis()
        ax.set_xlabel("importance (share of the residual it removes)")
    else:
        ax.text(0.5, 0.5, "no term stands out of the noise", transform=ax.transAxes,
                ha="center", color="0.4")
    ax.set_title("residual force terms (red: more resistance)", fontsize=10)

    ax = axes[1, 2]
    ids = [t["test_id"] for t in base.tests]
    x = np.arange(len(ids))
    ax.bar(x - 0.2, _test_scores(base, "score_cv"), 0.4, color="0.6", label="baseline")
    if diag.candidates:
        c = diag.candidates[0]
        ax.bar(x + 0.2, _test_scores(c.result, "score_cv"), 0.4, color="C2",
               label=f"with {c.effect}")
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_yscale("log")
    ax.set_xticks(x, ids, rotation=90, fontsize=7)
    ax.set_ylabel("held-out RMS residual / sigma")
    ax.legend(fontsize=8)
    ax.set_title("per-test held-out score", fontsize=10)

    prof = getattr(diag, "residual_profile", None) or {}
    if prof.get("available"):
        _plot_curves(axes[2, 0], prof)
        _plot_profile(axes[2, 1], prof, "depth_m", "depth [m]",
                      "missing force by depth (+- 1 SE)")
        axes[2, 1].sharex(axes[2, 0])
        _plot_profile(axes[2, 2], prof["velocity"], "velocity_mps", "velocity [m/s]",
                      "missing force by velocity (+- 1 SE)")
    else:
        _no_profile(axes[2, 0], prof, "force-penetration curves")
        _no_profile(axes[2, 1], prof, "depth profile")
        _no_profile(axes[2, 2], prof, "velocity profile")
    import textwrap
    fig.suptitle(title or "\n".join(textwrap.wrap(f"diagnose {base.campaign_name}: "
                                                  + diag.verdict, 170)), fontsize=10)
    save_figure(fig, path, dpi=_DPI)
    return fig


__all__ = ["plot_calibration", "plot_diagnosis"]
