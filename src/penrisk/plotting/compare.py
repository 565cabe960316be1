"""Measured against predicted, drawn: the figure of :func:`penrisk.compare.compare_drop_tests`."""

from __future__ import annotations

import math
import pathlib

import numpy as np

from penrisk.compare import QUANTITIES, CompareResult
from penrisk.plotting.figures import new_figure, save_figure


def plot_compare(result: CompareResult, path: str | pathlib.Path | None = None,
                 title: str | None = None):
    """Measured against predicted, drawn.

    Panels: measured vs predicted depth, payload peak g and crush (1:1 line, test ids,
    error bars from the ``*_sigma`` columns), the depth residual against ``v0`` coloured
    by soil, and one small panel per test with a time series, measured and predicted
    traces overlaid.  Drawn on matplotlib's Agg canvas (no pyplot, no backend change).

    Parameters
    ----------
    result : a :class:`~penrisk.compare.CompareResult`
    path : write the figure there as a PNG (atomically); None: only return it
    title : the figure's title (default: the campaign, the model and the RMSEs)

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.lines import Line2D

    ds = result.dataset
    ids = result.test_ids
    valid = ds["in_rmse"].values
    series_idx = [i for i in range(len(ids)) if bool(ds["has_series"].values[i])] \
        if "has_series" in ds else []
    n_cols_s = 4
    n_rows_s = -(-len(series_idx) // n_cols_s)
    fig = new_figure(16, 4.6 + 2.6 * n_rows_s)
    if n_rows_s:
        top, bottom = fig.subfigures(2, 1, height_ratios=[4.6, 2.6 * n_rows_s])
    else:
        top, bottom = fig, None
    axes = top.subplots(1, 4)

    requests: list = []  # test-id labels, placed once the layout is fixed
    soils = list(dict.fromkeys(str(s) for s in ds["soil"].values))
    colours = {s: f"C{k % 10}" for k, s in enumerate(soils)}
    soil_handles = [Line2D([], [], ls="", marker="o", color=colours[s], label=s) for s in soils]

    for ax, (q, label, scale, unit) in zip(axes[:3], (
            ("depth_m", "depth", 1.0, "m"), ("payload_peak_g", "payload peak", 1.0, "g"),
            ("crush_mm", "crush", 1.0, "mm"))):
        meas = np.asarray(ds[q].values, dtype=float) * scale
        pred = np.asarray(ds[f"predicted_{q}"].values, dtype=float) * scale
        sig = (np.asarray(ds[f"{q}_sigma"].values, dtype=float) * scale
               if f"{q}_sigma" in ds else np.full(len(ids), np.nan))
        have = np.isfinite(meas) & np.isfinite(pred)
        ax.set_title(f"{label} [{unit}]" + (f"   RMSE {result.rmse[q]:.3g}"
                                            if q in result.rmse and
                                            math.isfinite(result.rmse[q]) else ""),
                     fontsize=10)
        ax.set_xlabel(f"measured {label} [{unit}]")
        ax.set_ylabel(f"predicted {label} [{unit}]")
        if not have.any():
            ax.text(0.5, 0.5, "not measured", transform=ax.transAxes, ha="center",
                    va="center", color="0.4")
            continue
        for i in np.flatnonzero(have):
            c = colours[str(ds["soil"].values[i])]
            ax.errorbar(meas[i], pred[i], xerr=sig[i] if math.isfinite(sig[i]) else None,
                        fmt="o" if valid[i] else "x", color=c if valid[i] else "red",
                        ms=5, capsize=2, lw=1, alpha=0.9)
        lo = min(np.nanmin(meas[have] - np.nan_to_num(sig[have])), np.nanmin(pred[have]))
        hi = max(np.nanmax(meas[have] + np.nan_to_num(sig[have])), np.nanmax(pred[have]))
        pad = 0.08 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.1
        lo, hi = lo - pad, hi + pad
        ax.plot([lo, hi], [lo, hi], color="0.5", lw=0.8, ls="--", zorder=0)
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_aspect("equal", adjustable="box")
        requests.append((ax, meas[have], pred[have], [ids[i] for i in np.flatnonzero(have)]))
    axes[0].legend(handles=soil_handles, fontsize=8, loc="upper left", title="soil",
                   title_fontsize=8)

    ax = axes[3]
    v0 = np.asarray(ds["v0_mps"].values, dtype=float)
    res = np.asarray(ds["residual_depth_m"].values, dtype=float) * 1e3
    sig = (np.asarray(ds["depth_m_sigma"].values, dtype=float) * 1e3
           if "depth_m_sigma" in ds else np.full(len(ids), np.nan))
    ax.axhline(0.0, color="0.5", lw=0.8, ls="--")
    have = np.isfinite(res)
    for i in np.flatnonzero(have):
        c = colours[str(ds["soil"].values[i])]
        ax.errorbar(v0[i], res[i], yerr=sig[i] if math.isfinite(sig[i]) else None,
                    fmt="o" if valid[i] else "x", color=c if valid[i] else "red", ms=5,
                    capsize=2, lw=1)
    if have.any():
        requests.append((ax, v0[have], res[have], [ids[i] for i in np.flatnonzero(have)]))
    ax.margins(x=0.1)
    ax.set_title("depth residual (predicted - measured)", fontsize=10)
    ax.set_xlabel("impact velocity v0 [m/s]")
    ax.set_ylabel("depth residual [mm]")
    ax.legend(handles=soil_handles, fontsize=8, loc="best", title="soil", title_fontsize=8)

    if bottom is not None:
        s_axes = np.atleast_1d(bottom.subplots(n_rows_s, n_cols_s, squeeze=False)).ravel()
        for ax, i in zip(s_axes, series_idx):
            _series_panel(ax, ds, i, ids[i])
        for ax in s_axes[len(series_idx):]:
            ax.set_visible(False)
        bottom.suptitle("time series: measured (wide, light) and predicted (thin) traces",
                        fontsize=10)
        handles = _series_legend_handles(ds, series_idx)
        if len(series_idx) % n_cols_s:  # a free panel: the legend goes there
            free = s_axes[len(series_idx)]
            free.set_visible(True)
            free.axis("off")
            free.legend(handles=handles, loc="center", fontsize=8, frameon=False)
        else:
            bottom.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=8,
                          frameon=False)

    if title is None:
        names = {"depth_m": ("depth", "m"), "payload_peak_g": ("payload peak", "g"),
                 "nose_peak_g": ("nose peak", "g"), "crush_mm": ("crush", "mm")}
        parts = [f"{names[q][0]} {v:.3g} {names[q][1]}" for q, v in result.rmse.items()
                 if q in QUANTITIES and math.isfinite(v)]
        title = (f"campaign {result.campaign_name}: measured vs predicted, model "
                 f"{result.model_name}" + (f"   |   RMSE {', '.join(parts)}" if parts else ""))
        if result.excluded:
            title += f"   |   left out (x): {', '.join(result.excluded)}"
    fig.suptitle(title, fontsize=11)
    _place_labels(fig, requests)
    save_figure(fig, path)
    return fig


def _place_labels(fig, requests, fontsize=7.0):
    """Label points with test ids without overlaps (a greedy search over a few offsets).

    ``requests`` is a list of ``(ax, x, y, labels)``.  The layout is fixed first, so the
    search works in final display coordinates; points that coincide share one label
    (ids wrapped four to a line).
    """
    fig.draw_without_rendering()
    pt = fig.dpi / 72.0  # display pixels per point
    renderer = fig.canvas.get_renderer()
    for ax, x, y, labels in requests:
        xy = ax.transData.transform(np.column_stack([x, y]))
        bbox = ax.bbox
        groups: list[list[int]] = []
        for k, (px, py) in enumerate(xy):
            for g in groups:
                gx, gy = xy[g[0]]
                if abs(gx - px) <= 4 * pt and abs(gy - py) <= 4 * pt:
                    g.append(k)
                    break
            else:
                groups.append([k])
        markers = [(px - 4 * pt, py - 4 * pt, px + 4 * pt, py + 4 * pt) for px, py in xy]
        placed: list[tuple[float, float, float, float]] = []
        for g in sorted(groups, key=lambda g: -xy[g[0]][1]):
            ids = [labels[k] for k in g]
            text_lines = [",".join(ids[j:j + 4]) for j in range(0, len(ids), 4)]
            probe = ax.text(0, 0, "\n".join(text_lines), fontsize=fontsize)
            extent = probe.get_window_extent(renderer)
            probe.remove()
            w, h = extent.width + 1.0, extent.height + 1.0
            px, py = xy[g[0]]
            gap = 4 * pt
            candidates = [(gap, gap / 2), (gap, -h - gap / 2), (-w - gap, gap / 2),
                          (-w - gap, -h - gap / 2), (-w / 2, 1.5 * gap), (-w / 2, -h - 1.5 * gap)]
            for step in (1, 2, 3):
                candidates += [(gap, gap / 2 + step * h), (gap, -h - gap / 2 - step * h),
                               (-w - gap, gap / 2 + step * h), (-w - gap, -h - gap / 2 - step * h)]

            def cost(c):
                x0, y0 = px + c[0], py + c[1]
                box = (x0, y0, x0 + w, y0 + h)
                overlap = sum(_overlap(box, b) for b in placed)
                overlap += sum(_overlap(box, m) for k, m in enumerate(markers) if k not in g)
                outside = (max(0.0, bbox.x0 - box[0]) + max(0.0, box[2] - bbox.x1)
                           + max(0.0, bbox.y0 - box[1]) + max(0.0, box[3] - bbox.y1))
                return overlap + outside * h * 10

            best = min(candidates, key=lambda c: (cost(c) > 0, cost(c)))
            x0, y0 = px + best[0], py + best[1]
            placed.append((x0, y0, x0 + w, y0 + h))
            far = abs(best[1]) > 2 * h
            ax.annotate("\n".join(text_lines), (x[g[0]], y[g[0]]),
                        xytext=(best[0] / pt, best[1] / pt), textcoords="offset points",
                        ha="left", va="bottom", fontsize=fontsize, color="0.2",
                        annotation_clip=False, in_layout=False,
                        arrowprops=dict(arrowstyle="-", color="0.6", lw=0.5) if far else None)


def _overlap(a, b) -> float:
    dx = min(a[2], b[2]) - max(a[0], b[0])
    dy = min(a[3], b[3]) - max(a[1], b[1])
    return dx * dy if dx > 0 and dy > 0 else 0.0


_SERIES_STYLE = (("payload_g", "C0", "payload deceleration [g]"),
                 ("nose_g", "C1", "nose deceleration [g]"),
                 ("depth_m", "C2", "depth [m] (right axis)"))


def _series_legend_handles(ds, idx):
    from matplotlib.lines import Line2D
    handles = []
    for s, colour, label in _SERIES_STYLE:
        if any(np.isfinite(ds[f"series_{s}"].values[i]).any() for i in idx):
            handles += [Line2D([], [], color=colour, lw=3.5, alpha=0.35,
                               label=f"{label}, measured"),
                        Line2D([], [], color=colour, lw=1.0, label=f"{label}, predicted")]
    return handles


def _series_panel(ax, ds, i, tid):
    """Measured (wide light band) and predicted (thin line) traces of one test."""
    t = np.asarray(ds["series_t_s"].values[i], dtype=float)
    ok_t = np.isfinite(t)
    t_ms = t * 1e3
    ax.set_title(tid, fontsize=9)
    ax.set_xlabel("t [ms]", fontsize=8)
    ax.tick_params(labelsize=7)
    drew_g = False
    for s, colour, _ in _SERIES_STYLE[:2]:
        m = np.asarray(ds[f"series_{s}"].values[i], dtype=float)
        if np.isfinite(m).any():
            p = np.asarray(ds[f"predicted_series_{s}"].values[i], dtype=float)
            sel = ok_t & np.isfinite(m)
            ax.plot(t_ms[sel], m[sel], lw=3.5, alpha=0.35, color=colour,
                    solid_capstyle="butt")
            ax.plot(t_ms[ok_t], p[ok_t], lw=0.9, color=colour)
            drew_g = True
    if drew_g:
        ax.set_ylabel("deceleration [g]", fontsize=8)
    m = np.asarray(ds["series_depth_m"].values[i], dtype=float)
    if np.isfinite(m).any():
        p = np.asarray(ds["predicted_series_depth_m"].values[i], dtype=float)
        ax2 = ax.twinx() if drew_g else ax
        sel = ok_t & np.isfinite(m)
        colour = _SERIES_STYLE[2][1]
        ax2.plot(t_ms[sel], m[sel], lw=3.5, alpha=0.35, color=colour, solid_capstyle="butt")
        ax2.plot(t_ms[ok_t], p[ok_t], lw=0.9, color=colour)
        ax2.set_ylabel("depth [m]", fontsize=8, color=colour if drew_g else "black")
        ax2.tick_params(labelsize=7)


__all__ = ["plot_compare"]
