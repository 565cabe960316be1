"""Measured against predicted: run the model on every test of a campaign and compare.

This is where a user first sees where the model fails.  Plain Python over xarray, for a
notebook as much as for ``penrisk compare``:

>>> from penrisk.compare import compare_campaign, plot_compare
>>> from penrisk.measurements import shipped_campaign_path
>>> result = compare_campaign(shipped_campaign_path("paper-table5"))
>>> print(result.table())
>>> result.rmse["depth_m"]          # [m]
>>> result.dataset["residual_depth_m"].sel(test_id="T03")
>>> plot_compare(result, "compare.png")

Conventions
-----------
- Residual = predicted - measured, in the units of the campaign's ``tests.csv`` columns:
  ``depth_m`` [m], ``payload_peak_g`` and ``nose_peak_g`` [g0], ``crush_mm`` [mm].
- The predicted depth is the deepest point of the nose tip (MODEL.md "Outputs"); measured
  depths are taken at rest, after the soil's elastic spring-back of a few mm.  The
  comparison shows that difference; it does not correct for it.
- A test whose prediction diverged or timed out is flagged and left out of every RMSE.
- Time series: the predicted trace is linearly interpolated onto each test's measured
  ``series_t_s``.  Before impact (``t < 0``) there is no prediction (NaN); after the
  predicted stop the bodies are at rest, so the last recorded state is held.  A measured
  grid on the kernel's own record times (multiples of ``dt_s``) is matched exactly.
- Young's empirical depth (:func:`penrisk.empirical.young.young_depth_m`) is shown where
  the test's soil has an ``S_number``: total mass ``m_prim + m_payload``, the body diameter,
  ``v0``, ``S`` and the nose length (ogive nose).  It is an independent cross-check, not
  part of any RMSE of the model.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from penrisk.io.files import atomic_path
from penrisk.measurements.campaign import (
    MEASURED,
    SERIES_SIGNALS,
    campaign_impacts,
    read_campaign,
)
from penrisk.parameters import Soil, Solver

QUANTITIES = ("depth_m", "payload_peak_g", "nose_peak_g", "crush_mm")
"""The scalar results compared, named like the measured columns of ``tests.csv``."""

SERIES_QUANTITIES = tuple(f"series_{s}" for s in SERIES_SIGNALS)
"""The time-series signals compared: ``series_payload_g``, ``series_nose_g``,
``series_depth_m``."""

_UNITS = {"depth_m": "m", "payload_peak_g": "g0", "nose_peak_g": "g0", "crush_mm": "mm",
          "series_payload_g": "g0", "series_nose_g": "g0", "series_depth_m": "m"}
_LONG = {"depth_m": "penetration depth (deepest point of the nose tip)",
         "payload_peak_g": "peak payload deceleration",
         "nose_peak_g": "peak nose deceleration",
         "crush_mm": "final load limiter crush",
         "series_payload_g": "payload deceleration",
         "series_nose_g": "nose deceleration",
         "series_depth_m": "nose tip depth"}
# kernel output -> (name here, scale to the campaign's unit)
_FROM_KERNEL = {"depth_m": ("depth_m", 1.0), "payload_peak_g": ("payload_peak_g", 1.0),
                "nose_peak_g": ("nose_peak_g", 1.0), "crush_m": ("crush_mm", 1e3)}
# trace channel -> series signal
_TRACE_CHANNEL = {"payload_g": "payload_g", "nose_g": "nose_g", "depth_m": "z_m"}
_FLAGS = ("bottomed", "timed_out", "diverged")
_FLAG_LONG = {"bottomed": "predicted: the load limiter ran out of stroke under load",
              "timed_out": "predicted: t_max reached before both bodies stopped "
                           "(left out of the RMSE)",
              "diverged": "predicted: the integration diverged (left out of the RMSE)"}
SIGMA_LIMIT = 2.0
"""A residual beyond this many measurement sigmas is flagged in the table and JSON."""

assert set(QUANTITIES) == set(MEASURED)


# --------------------------------------------------------------------------- predict

def predict_campaign(ds: xr.Dataset, soils: Mapping[str, Soil] | None = None, model=None,
                     theta: Sequence[float] | None = None, dt_s: float = 1e-5,
                     trace: bool = True, t_max_s: float = 2.0) -> xr.Dataset:
    """Predict every test of a campaign in one kernel call.

    Parameters
    ----------
    ds : xarray.Dataset
        A campaign, as :func:`penrisk.measurements.read_campaign` returns it.
    soils : mapping of str to Soil, optional
        Soils that replace the campaign's own, by name (e.g. calibrated ones).
    model : penrisk.Model, optional
        The model variant (effects switched on); default :data:`penrisk.BASELINE`.
    theta : sequence of float, optional
        The model's effect parameters, in ``model.param_names`` order; default the
        model's own values (``model.theta``).  The same for every test.
    dt_s : float
        RK23 step [s].
    trace : bool
        Record the time series of the tests that have a measured series, and interpolate
        them onto the measured times.  Each traced test holds its full record in memory
        while the kernel runs (``t_max_s / dt_s`` samples of 12 channels: about 19 MB at
        the defaults).
    t_max_s : float
        Give-up time [s] of every impact (flag ``timed_out``).

    Returns
    -------
    xarray.Dataset
        On dimension ``test`` (coordinate ``test_id``, as ``ds``): ``predicted_depth_m``
        [m], ``predicted_payload_peak_g`` and ``predicted_nose_peak_g`` [g0],
        ``predicted_crush_mm`` [mm], ``predicted_t_stop_s`` [s], the flags ``bottomed``,
        ``timed_out``, ``diverged`` (bool) and, on ``(test, time)``,
        ``predicted_series_payload_g``, ``predicted_series_nose_g`` [g0] and
        ``predicted_series_depth_m`` [m] at the measured ``series_t_s`` (NaN where there is
        no measured time, or with ``trace=False``).
    """
    from penrisk.effects.registry import BASELINE
    from penrisk.simulate import impact_row, run_rows

    model = BASELINE if model is None else model
    solver = Solver(dt_s=dt_s, t_max_s=t_max_s)
    impacts = campaign_impacts(ds, soils, solver)
    ids = [str(t) for t in ds["test_id"].values]
    rows = np.stack([impact_row(i, model, theta) for i in impacts])
    t_meas = _series_times(ds)
    has_series = np.isfinite(t_meas).any(axis=1)
    trace_rows = [i for i in range(len(ids)) if trace and has_series[i]]
    outputs, traces = run_rows(rows, model=model, t_max_s=t_max_s, trace_rows=trace_rows,
                               labels=ids)

    data: dict[str, tuple] = {}
    for kname, (q, scale) in _FROM_KERNEL.items():
        data[f"predicted_{q}"] = ("test", outputs[kname] * scale,
                                  {"units": _UNITS[q], "long_name": f"predicted {_LONG[q]}"})
    data["predicted_t_stop_s"] = ("test", outputs["t_stop_s"],
                                  {"units": "s", "long_name": "predicted time when both "
                                   "bodies stopped moving down"})
    data["predicted_energy_residual"] = ("test", outputs["energy_residual"],
                                         {"units": "1", "long_name": "relative error of the "
                                          "predicted run's work-energy balance"})
    for flag in _FLAGS:
        data[flag] = ("test", np.asarray(outputs[flag], dtype=bool),
                      {"units": "", "long_name": _FLAG_LONG[flag]})

    series = {s: np.full(t_meas.shape, np.nan) for s in SERIES_SIGNALS}
    for i, tr in zip(trace_rows, traces):
        t_rec = tr["time"].values
        if len(t_rec) == 0:
            continue
        t = t_meas[i]
        ok = np.isfinite(t) & (t >= 0.0)
        for s in SERIES_SIGNALS:
            series[s][i, ok] = np.interp(t[ok], t_rec, tr[_TRACE_CHANNEL[s]].values)
    for s in SERIES_SIGNALS:
        q = f"series_{s}"
        data[f"predicted_{q}"] = (("test", "time"), series[s],
                                  {"units": _UNITS[q], "long_name": f"predicted {_LONG[q]} "
                                   "at the measured series_t_s (NaN-padded)"})

    out = xr.Dataset(
        data, coords={"test_id": ("test", np.array(ids, dtype=str),
                                  dict(ds["test_id"].attrs))},
        attrs={"model": model.name,
               "theta": [float(x) for x in (model.theta if theta is None else theta)],
               "dt_s": float(dt_s), "t_max_s": float(t_max_s),
               "campaign_name": ds.attrs.get("campaign_name", "")})
    return out.set_xindex("test_id")


def _series_times(ds: xr.Dataset) -> np.ndarray:
    if "series_t_s" in ds:
        return np.asarray(ds["series_t_s"].values, dtype=np.float64)
    return np.empty((ds.sizes["test"], 0))


# --------------------------------------------------------------------------- compare

def _rmse(residuals: np.ndarray) -> tuple[float, int]:
    r = np.asarray(residuals, dtype=np.float64).ravel()
    r = r[np.isfinite(r)]
    if len(r) == 0:
        return math.nan, 0
    return float(np.sqrt(np.mean(r * r))), int(len(r))


@dataclass
class CompareResult:
    """Measured against predicted, test by test, for one campaign and model.

    Attributes
    ----------
    dataset : xarray.Dataset
        The campaign (every variable of :func:`~penrisk.measurements.read_campaign`), plus
        the prediction (:func:`predict_campaign`), ``residual_<q>`` (predicted - measured)
        for every ``q`` of :data:`QUANTITIES` and :data:`SERIES_QUANTITIES`,
        ``in_rmse`` (bool: the prediction is valid, neither diverged nor timed out) and
        ``young_depth_m`` [m] (NaN where the soil has no ``S_number``).
    rmse : dict of str to float
        Root-mean-square residual per measured quantity, over valid tests (series: over
        every sample of every valid test), in the quantity's unit; a key only for a
        quantity with at least one measured value.  NaN if every such test is excluded.
    rmse_n : dict of str to int
        How many values (tests, or series samples) each RMSE is taken over.
    model_name : str
        The model variant.
    """

    dataset: xr.Dataset
    rmse: dict[str, float]
    rmse_n: dict[str, int]
    model_name: str
    dt_s: float = 1e-5
    young_rmse: dict[str, float] = field(default_factory=dict)

    # ---------------------------------------------------------------- accessors
    @property
    def campaign_name(self) -> str:
        return str(self.dataset.attrs.get("campaign_name", ""))

    @property
    def test_ids(self) -> list[str]:
        return [str(t) for t in self.dataset["test_id"].values]

    @property
    def excluded(self) -> list[str]:
        """Tests left out of every RMSE (their prediction diverged or timed out)."""
        keep = self.dataset["in_rmse"].values
        return [t for t, k in zip(self.test_ids, keep) if not k]

    @property
    def has_stones(self) -> np.ndarray:
        return np.asarray(self.dataset["stones"].values != "none", dtype=bool)

    def residuals(self) -> xr.Dataset:
        """The ``residual_<q>`` variables alone (predicted - measured)."""
        names = [v for v in self.dataset.data_vars if str(v).startswith("residual_")]
        return self.dataset[names]

    def rmse_where(self, mask) -> dict[str, float]:
        """RMSE per scalar quantity of :attr:`rmse` over the valid tests where ``mask``."""
        mask = np.asarray(mask, dtype=bool) & self.dataset["in_rmse"].values
        return {q: _rmse(self.dataset[f"residual_{q}"].values[mask])[0]
                for q in self.rmse if q in QUANTITIES}

    def beyond_sigma(self, i: int) -> list[str]:
        """Quantities of test ``i`` whose |residual| exceeds ``SIGMA_LIMIT`` sigmas (none for
        a test whose prediction is not valid)."""
        out: list[str] = []
        if not bool(self.dataset["in_rmse"].values[i]):
            return out
        for q in QUANTITIES:
            sig = f"{q}_sigma"
            if sig not in self.dataset:
                continue
            r = float(self.dataset[f"residual_{q}"].values[i])
            s = float(self.dataset[sig].values[i])
            if math.isfinite(r) and math.isfinite(s) and abs(r) > SIGMA_LIMIT * s:
                out.append(q)
        return out

    # ---------------------------------------------------------------- JSON
    def to_json_dict(self) -> dict:
        """A JSON-ready dict (NaN as None): tests with measured/predicted pairs, and RMSEs.

        ``{"campaign", "model", "dt_s", "tests": [{"test_id", "soil", "v0_mps", "stones",
        "depth_m": {"measured", "predicted"}, "payload_peak_g": ..., "nose_peak_g": ...,
        "crush_mm": ..., "young_depth_m" (where the soil has an S_number), "flags":
        {"bottomed", "timed_out", "diverged"}, "in_rmse", "beyond_2_sigma": [...]}, ...],
        "rmse": {quantity: value}, "rmse_n": {quantity: count}, "excluded_from_rmse":
        [...]}``, plus ``"rmse_without_stones"`` when some tests had stones and
        ``"young_rmse"`` when some soil has an ``S_number``.
        """
        ds = self.dataset
        tests = []
        for i, tid in enumerate(self.test_ids):
            entry: dict = {"test_id": tid, "soil": str(ds["soil"].values[i]),
                           "v0_mps": _num(ds["v0_mps"].values[i]),
                           "stones": str(ds["stones"].values[i])}
            for q in QUANTITIES:
                entry[q] = {"measured": _num(ds[q].values[i]),
                            "predicted": _num(ds[f"predicted_{q}"].values[i])}
            y = float(ds["young_depth_m"].values[i])
            if math.isfinite(y):
                entry["young_depth_m"] = y
            entry["flags"] = {f: bool(ds[f].values[i]) for f in _FLAGS}
            entry["in_rmse"] = bool(ds["in_rmse"].values[i])
            entry[f"beyond_{SIGMA_LIMIT:g}_sigma"] = self.beyond_sigma(i)
            tests.append(entry)
        out = {"campaign": self.campaign_name,
               "campaign_path": ds.attrs.get("campaign_path"),
               "model": self.model_name, "dt_s": self.dt_s,
               "tests": tests,
               "rmse": {k: _num(v) for k, v in self.rmse.items()},
               "rmse_n": dict(self.rmse_n),
               "excluded_from_rmse": self.excluded}
        stones = self.has_stones
        if stones.any() and (~stones).any():
            out["rmse_without_stones"] = {k: _num(v)
                                          for k, v in self.rmse_where(~stones).items()}
        if self.young_rmse:
            out["young_rmse"] = {k: _num(v) for k, v in self.young_rmse.items()}
        return out

    # ---------------------------------------------------------------- table
    def table(self) -> str:
        """A fixed-width text table, test by test, then the RMSE lines."""
        ds = self.dataset
        n = len(self.test_ids)
        young = bool(np.isfinite(ds["young_depth_m"].values).any())
        id_w = max([4] + [len(t) for t in self.test_ids])
        soil_w = max([4] + [len(str(s)) for s in ds["soil"].values])
        stone_w = max([6] + [len(str(s)) for s in ds["stones"].values])
        w = 6  # one number

        groups = [("depth [m]", "depth_m", ".3f"), ("payload [g]", "payload_peak_g", ".1f")]
        if np.isfinite(ds["nose_peak_g"].values).any():
            groups.append(("nose [g]", "nose_peak_g", ".1f"))
        groups.append(("crush [mm]", "crush_mm", ".1f"))

        left1 = " " * (id_w + soil_w + stone_w + 14)
        left2 = f"{'test':<{id_w}}  {'soil':<{soil_w}}  {'v0':>6}  {'stones':<{stone_w}}"
        left0 = f"{'':<{id_w}}  {'':<{soil_w}}  {'[m/s]':>6}  {'':<{stone_w}}"
        head1, head2, units = left1, left2, left0
        for title, _, _ in groups:
            head1 += "  " + f"{title:^{2 * w + 1}}"
            head2 += "  " + f"{'meas':>{w}} {'pred':>{w}}"
            units += "  " + " " * (2 * w + 1)
        head1 += "  " + f"{'depth':>7}"
        head2 += "  " + f"{'resid':>7}"
        units += "  " + f"{'[mm]':>7}"
        if young:
            head1 += "  " + f"{'Young':>6}"
            head2 += "  " + f"{'depth':>6}"
            units += "  " + f"{'[m]':>6}"
        head2 += "  flags"
        body = []
        for i, tid in enumerate(self.test_ids):
            row = (f"{tid:<{id_w}}  {str(ds['soil'].values[i]):<{soil_w}}  "
                   f"{float(ds['v0_mps'].values[i]):6.2f}  "
                   f"{str(ds['stones'].values[i]):<{stone_w}}")
            for _, q, fmt in groups:
                row += ("  " + _cell(ds[q].values[i], fmt, w) + " "
                        + _cell(ds[f"predicted_{q}"].values[i], fmt, w))
            row += "  " + _cell(ds["residual_depth_m"].values[i] * 1e3, "+.0f", 7)
            if young:
                row += "  " + _cell(ds["young_depth_m"].values[i], ".3f", 6)
            flags = ["bottomed"] if ds["bottomed"].values[i] else []
            flags += [f"{f.upper().replace('_', '-')}*" for f in ("timed_out", "diverged")
                      if ds[f].values[i]]
            flags += [f"{q.split('_')[0]}>{SIGMA_LIMIT:g}sig" for q in self.beyond_sigma(i)]
            body.append((row + "  " + " ".join(flags)).rstrip())
        width = max(len(x) for x in [head2, *body])
        excluded = self.excluded
        lines = [f"campaign {self.campaign_name or '?'}: {n} tests, model {self.model_name}, "
                 f"dt {self.dt_s:g} s", "", head1.rstrip(), head2, units.rstrip(),
                 "-" * width, *body, "-" * width]
        lines += [
            "meas = measured, pred = predicted, '-' = not measured; depth resid = predicted "
            "- measured depth.",
            "Predicted depth is the deepest point; measured depth is at rest (after the "
            "soil's elastic spring-back).",
            f"flags: bottomed = limiter out of stroke; <q>>{SIGMA_LIMIT:g}sig = |residual| "
            f"above {SIGMA_LIMIT:g} measurement sigmas"
            + ("; * = prediction not valid, left out of the RMSE." if excluded else "."),
        ]
        if young:
            lines.append("Young depth: Young's empirical equation (SAND97-2426, as restated "
                         "in MODEL.md) for soils with an S_number; a cross-check only.")
        lines.append("")
        lines.append("RMSE of predicted - measured, over the tests with a valid prediction ("
                     + (f"left out, diverged or timed out: {', '.join(excluded)}"
                        if excluded else "none left out") + "):")
        stones = self.has_stones
        split = bool(stones.any() and (~stones).any())
        no_stone = self.rmse_where(~stones) if split else {}
        if not self.rmse:
            lines.append("  (the campaign has no measured values)")
        for q, v in self.rmse.items():
            unit = "g" if _UNITS[q] == "g0" else _UNITS[q]
            fmt = ".4f" if unit == "m" else ".2f"
            what = "samples" if q.startswith("series_") else "tests"
            text = f"  {q:<17} {_cell(v, fmt, 8)} {unit:<2}  over {self.rmse_n[q]:>4} {what}"
            if q in no_stone:
                keep = ~stones & ds["in_rmse"].values
                n_ns = int(np.isfinite(ds[f"residual_{q}"].values[keep]).sum())
                text += (f"   without stones: {_cell(no_stone[q], fmt, 8)} {unit:<2}  "
                         f"over {n_ns:>4} tests")
            lines.append(text)
        for q, v in self.young_rmse.items():
            lines.append(f"  {'Young ' + q:<17} {_cell(v, '.4f', 8)} m   (Young's equation "
                         f"against measured; a cross-check)")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.table()


def _cell(x, fmt: str, w: int) -> str:
    """``x`` right-aligned in ``w`` characters, ``-`` for NaN; a leading ``+`` in ``fmt``
    shows the sign."""
    x = float(x)
    if not math.isfinite(x):
        return f"{'-':>{w}}"
    sign = "+" if fmt.startswith("+") else ""
    return f"{x:{sign}{w}{fmt.lstrip('+')}}"


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def compare_campaign(path_or_ds, soils: Mapping[str, Soil] | None = None, model=None,
                     theta: Sequence[float] | None = None, dt_s: float = 1e-5,
                     t_max_s: float = 2.0) -> CompareResult:
    """Predict every test of a campaign and compare with what was measured.

    Parameters
    ----------
    path_or_ds : str, path-like or xarray.Dataset
        A campaign directory, or a dataset from :func:`~penrisk.measurements.read_campaign`.
    soils, model, theta, dt_s, t_max_s
        As :func:`predict_campaign`.

    Returns
    -------
    CompareResult
    """
    from penrisk.effects.registry import BASELINE
    from penrisk.empirical.young import young_depth_m

    model = BASELINE if model is None else model
    ds = path_or_ds if isinstance(path_or_ds, xr.Dataset) else read_campaign(path_or_ds)
    pred = predict_campaign(ds, soils, model, theta, dt_s=dt_s, t_max_s=t_max_s)
    out = ds.copy()
    for name, var in pred.data_vars.items():
        out[name] = (var.dims, var.values, dict(var.attrs))
    valid = ~(pred["diverged"].values | pred["timed_out"].values)
    out["in_rmse"] = ("test", valid, {"units": "", "long_name": "the prediction is valid "
                                      "(neither diverged nor timed out) and enters the RMSE"})

    rmse, rmse_n = {}, {}
    for q in QUANTITIES:
        measured = np.asarray(ds[q].values, dtype=np.float64)
        resid = pred[f"predicted_{q}"].values - measured
        out[f"residual_{q}"] = ("test", resid, {"units": _UNITS[q], "long_name":
                                                f"residual (predicted - measured) of the {_LONG[q]}"})
        if np.isfinite(measured).any():
            rmse[q], rmse_n[q] = _rmse(resid[valid])
    for q in SERIES_QUANTITIES:
        measured = (np.asarray(ds[q].values, dtype=np.float64) if q in ds
                    else np.full(pred[f"predicted_{q}"].shape, np.nan))
        resid = pred[f"predicted_{q}"].values - measured
        out[f"residual_{q}"] = (("test", "time"), resid,
                                {"units": _UNITS[q], "long_name": f"residual (predicted - "
                                 f"measured) of the {_LONG[q]} (NaN-padded)"})
        if np.isfinite(measured).any():
            rmse[q], rmse_n[q] = _rmse(resid[valid])

    # Young's depth from the soils actually simulated (an override's S_number wins).
    impacts = campaign_impacts(ds, soils)
    young = np.full(len(impacts), np.nan)
    for i, imp in enumerate(impacts):
        s = imp.soil.S_number
        if s is not None and math.isfinite(s):
            p = imp.probe
            young[i] = young_depth_m(p.m_prim_kg + p.m_payload_kg, p.diameter_m, imp.v0_mps,
                                     s, p.nose_length_m)
    out["young_depth_m"] = ("test", young, {
        "units": "m", "long_name": "penetration depth by Young's empirical equation "
        "(SAND97-2426, MODEL.md restatement; NaN: soil has no S_number)"})
    young_rmse = {}
    measured_depth = np.asarray(ds["depth_m"].values, dtype=np.float64)
    if np.isfinite(young).any() and np.isfinite(measured_depth).any():
        y_r, n = _rmse(young - measured_depth)
        if n:
            young_rmse["depth_m"] = y_r
    out.attrs.update({"model": model.name, "dt_s": float(dt_s), "t_max_s": float(t_max_s)})
    return CompareResult(dataset=out, rmse=rmse, rmse_n=rmse_n, model_name=model.name,
                         dt_s=float(dt_s), young_rmse=young_rmse)


# --------------------------------------------------------------------------- plot

def write_text_atomic(text: str, path) -> pathlib.Path:
    """Write ``text`` to ``path`` through a temporary file in the same directory."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return pathlib.Path(path)


def write_json(result: CompareResult, path) -> pathlib.Path:
    """Write :meth:`CompareResult.to_json_dict` as JSON (indent 2, NaN as null), atomically."""
    import json
    text = json.dumps(result.to_json_dict(), indent=2, allow_nan=False)
    return write_text_atomic(text + "\n", path)


def plot_compare(result: CompareResult, path, title: str | None = None) -> pathlib.Path:
    """Draw measured against predicted and save it as a PNG (atomically).

    Panels: measured vs predicted depth, payload peak g and crush (1:1 line, test ids,
    error bars from the ``*_sigma`` columns), the depth residual against ``v0`` coloured
    by soil, and one small panel per test with a time series, measured and predicted
    traces overlaid.  Uses matplotlib's Agg canvas directly (no pyplot, no global backend
    change).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    ds = result.dataset
    ids = result.test_ids
    valid = ds["in_rmse"].values
    series_idx = [i for i in range(len(ids)) if bool(ds["has_series"].values[i])] \
        if "has_series" in ds else []
    n_cols_s = 4
    n_rows_s = -(-len(series_idx) // n_cols_s)
    fig = Figure(figsize=(16, 4.6 + 2.6 * n_rows_s), layout="constrained")
    FigureCanvasAgg(fig)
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

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    return pathlib.Path(path)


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
