"""The Python API over the kernel: one impact, or a batch of impacts given as arrays.

>>> import penrisk
>>> r = penrisk.simulate(penrisk.Impact(penrisk.presets.LAB, penrisk.presets.WF34, v0_mps=9.6))
>>> r.depth_m, r.payload_peak_g
>>> out = penrisk.simulate_batch({"v0_mps": np.linspace(40, 60, 1000)},
...                              base=penrisk.Impact(penrisk.presets.MML, penrisk.presets.MARS_DEM, 50.0))
>>> out["depth_m"]  # one value per impact
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from penrisk.core.layout import DT, INPUTS, N_INPUTS, N_OUTPUTS, N_TRACE, OUTPUTS, TRACE
from penrisk.core.stability import check_step
from penrisk.effects.registry import BASELINE, Model
from penrisk.parameters import Impact, ParameterError

_BOOL_OUTPUTS = ("bottomed", "timed_out", "diverged")

OUTPUT_UNITS = {
    "depth_m": ("m", "penetration depth of the nose tip (deepest point)"),
    "payload_peak_g": ("1", "peak payload deceleration in g0"),
    "nose_peak_g": ("1", "peak nose deceleration in g0"),
    "crush_m": ("m", "final plastic crush of the load limiter"),
    "bottomed": ("1", "load limiter ran out of stroke under load"),
    "timed_out": ("1", "t_max reached before both bodies stopped"),
    "t_stop_s": ("s", "time when both bodies stopped moving down"),
    "exposed_length_m": ("m", "body length left above the surface"),
    "payload_pulse_s": ("s", "time the payload deceleration stays above half its peak"),
    "diverged": ("1", "integration diverged (NaN or runaway): outputs are not valid"),
    "energy_residual": ("1", "relative error of the work-energy balance"),
    "n_steps": ("1", "RK23 steps taken"),
    "max_step_error_m": ("m", "largest embedded error estimate of the depth in one step"),
}


def impact_row(impact: Impact, model: Model = BASELINE, theta: Sequence[float] | None = None) -> np.ndarray:
    """The kernel's input row for one :class:`~penrisk.parameters.Impact` [SI units]."""
    impact.validate()
    p, s, lim = impact.probe, impact.soil, impact.probe.limiter
    values = {
        "v0_mps": impact.v0_mps,
        "gravity_mps2": impact.gravity,
        "m_prim_kg": p.m_prim_kg,
        "m_payload_kg": p.m_payload_kg,
        "has_limiter": 0.0 if lim is None else 1.0,
        # A rigid payload never reads the limiter columns; finite values keep rows clean.
        "f_lim_N": 1.0 if lim is None else lim.f_lim_N,
        "k_ll_Npm": 1.0 if lim is None else lim.k_ll_Npm,
        "stroke_m": 0.0 if lim is None else lim.stroke_m,
        "k_stop_Npm": 1.0 if lim is None else lim.k_stop,
        "guard_m": 0.0 if lim is None else lim.guard_m,
        "diameter_m": p.diameter_m,
        "body_length_m": p.body_length_m,
        "nose_length_m": p.nose_length_m,
        "ogive_radius_m": p.ogive_radius_m,
        "rho_kgm3": s.rho_kgm3,
        "E_Pa": s.E_Pa,
        "nu": s.nu,
        "mu": s.mu,
        "K0": s.k0,
        "Cd": s.Cd,
        "Cms": s.Cms,
        "dt_s": impact.solver.dt_s,
        "rock_diameter_m": impact.rock_diameter_m,
        "rock_mass_kg": impact.rock_mass_kg,
        "rock_bluntness": impact.rock_bluntness,
    }
    theta = model.theta if theta is None else list(theta)
    if len(theta) != len(model.param_names):
        raise ParameterError(f"model {model.name} takes {len(model.param_names)} effect "
                             f"parameters {model.param_names}, got {len(theta)}")
    row = np.array([values[k] for k in INPUTS] + [float(t) for t in theta], dtype=np.float64)
    if impact.solver.depth_tol_m is not None:
        from penrisk.core.stepsize import choose_dt
        row[DT] = choose_dt(row[None, :], impact.solver.depth_tol_m)[0]
    return row


def rows_from_table(table: Mapping[str, object], base: Impact | None = None,
                    model: Model = BASELINE) -> np.ndarray:
    """Kernel rows from columns: every key of ``INPUTS`` (or an effect parameter name).

    Columns broadcast against each other; a column that is not given comes from ``base``.
    """
    names = list(INPUTS) + model.param_names
    unknown = [k for k in table if k not in names]
    if unknown:
        from penrisk._util import did_you_mean
        k = unknown[0]
        raise ParameterError(f"unknown impact column {k!r}{did_you_mean(k, names)}; "
                             f"columns are {', '.join(names)}")
    defaults = impact_row(base, model) if base is not None else None
    arrays = [np.asarray(v, dtype=np.float64) for v in table.values()]
    n = np.broadcast_shapes(*(a.shape for a in arrays)) if arrays else (1,)
    if len(n) != 1:
        raise ParameterError(f"impact columns must be 1-D arrays or scalars, got shape {n}")
    rows = np.empty((n[0], len(names)), dtype=np.float64)
    for j, name in enumerate(names):
        if name in table:
            rows[:, j] = np.broadcast_to(np.asarray(table[name], dtype=np.float64), n)
        elif defaults is not None:
            rows[:, j] = defaults[j]
        elif j >= N_INPUTS:
            rows[:, j] = model.theta[j - N_INPUTS]  # an effect parameter: the model's value
        else:
            raise ParameterError(f"impact column {name!r} is missing and no base impact is given")
    _validate_rows(rows)
    return rows


def _validate_rows(rows: np.ndarray) -> None:
    bad = ~np.isfinite(rows)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise ParameterError(f"impact row {i}: column {INPUTS[j] if j < N_INPUTS else j!r} is "
                             f"{rows[i, j]!r}; every input must be a finite number")
    from penrisk.core import layout as L
    for col, test, what in (
        (L.V0, rows[:, L.V0] > 0, "must be > 0 (moving down at impact)"),
        (L.M_PRIM, rows[:, L.M_PRIM] > 0, "must be > 0"),
        (L.M_PL, rows[:, L.M_PL] > 0, "must be > 0"),
        (L.GRAV, rows[:, L.GRAV] >= 0, "must be >= 0"),
        (L.NU, (rows[:, L.NU] >= 0) & (rows[:, L.NU] < 0.5), "must be in [0, 0.5)"),
        (L.DT, rows[:, L.DT] > 0, "must be > 0"),
        (L.DIAM, rows[:, L.DIAM] > 0, "must be > 0"),
        (L.E_SOIL, rows[:, L.E_SOIL] > 0, "must be > 0"),
        (L.RHO, rows[:, L.RHO] > 0, "must be > 0"),
        (L.K_LL, (rows[:, L.HAS_LL] == 0) | (rows[:, L.K_LL] > 0), "must be > 0"),
        (L.F_LIM, (rows[:, L.HAS_LL] == 0) | (rows[:, L.F_LIM] > 0), "must be > 0"),
    ):
        if not test.all():
            i = int(np.argmin(test))
            raise ParameterError(f"impact row {i}: {INPUTS[col]} = {rows[i, col]!r} {what}")


@dataclass
class ImpactResult:
    """Outputs of one impact (MODEL.md "Outputs per impact"), and its time series."""

    depth_m: float
    payload_peak_g: float
    nose_peak_g: float
    crush_m: float
    bottomed: bool
    timed_out: bool
    t_stop_s: float
    exposed_length_m: float
    payload_pulse_s: float
    diverged: bool
    energy_residual: float
    n_steps: int
    max_step_error_m: float
    trace: object = None  # xarray.Dataset of the time series, when asked for

    def summary(self) -> str:
        flags = [f for f in ("bottomed", "timed_out", "diverged") if getattr(self, f)]
        return "\n".join([
            f"depth            {self.depth_m:10.4f} m",
            f"exposed length   {self.exposed_length_m:10.4f} m",
            f"payload peak     {self.payload_peak_g:10.2f} g",
            f"nose peak        {self.nose_peak_g:10.2f} g",
            f"payload pulse    {self.payload_pulse_s * 1e3:10.2f} ms (above half peak)",
            f"limiter crush    {self.crush_m * 1e3:10.2f} mm",
            f"stop time        {self.t_stop_s:10.4f} s",
            f"flags            {', '.join(flags) if flags else 'none'}",
            f"energy residual  {self.energy_residual:10.2e}  ({self.n_steps} RK23 steps)",
        ])


def run_rows(rows: np.ndarray, *, model: Model = BASELINE, t_max_s: float = 2.0,
             trace_rows: Sequence[int] = (), trace_stride: int = 1, labels=None,
             parallel: bool = True):
    """Run the kernel on prepared rows.

    Returns ``(outputs, traces)``: ``outputs`` maps every name of ``OUTPUTS`` to an array
    with one value per row (flags as bool, ``n_steps`` as int); ``traces`` is a list of
    xarray Datasets, one per entry of ``trace_rows``.
    """
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] != N_INPUTS + len(model.param_names):
        raise ParameterError(f"rows must have shape (n, {N_INPUTS + len(model.param_names)}) "
                             f"for model {model.name}, got {rows.shape}")
    if not (t_max_s > 0):
        raise ParameterError(f"t_max_s = {t_max_s!r} must be > 0")
    check_step(rows, labels)
    kernel = model.kernel
    out = np.empty((len(rows), N_OUTPUTS))
    trace_rows = list(trace_rows)
    slot = np.full(len(rows), -1, dtype=np.int64)
    for k, i in enumerate(trace_rows):
        slot[i] = k
    trace_stride = max(1, int(trace_stride))
    if trace_rows:
        n_rec = int(np.ceil(t_max_s / rows[trace_rows, DT].min() / trace_stride)) + 2
    else:
        n_rec = 0
    traces = np.zeros((len(trace_rows), n_rec, N_TRACE))
    trace_len = np.zeros(len(trace_rows), dtype=np.int64)
    if parallel or trace_rows:
        kernel.run_batch(rows, float(t_max_s), slot, traces, trace_stride, out, trace_len)
    else:
        kernel.run_serial(rows, float(t_max_s), out)
    outputs = {}
    for j, name in enumerate(OUTPUTS):
        col = out[:, j]
        if name in _BOOL_OUTPUTS:
            outputs[name] = col == 1.0
        elif name == "n_steps":
            outputs[name] = col.astype(np.int64)
        else:
            outputs[name] = col.copy()
    return outputs, [_trace_dataset(traces[k, : trace_len[k]]) for k in range(len(trace_rows))]


def _trace_dataset(rec: np.ndarray):
    import xarray as xr

    data = {}
    for j, (name, units, long_name) in enumerate(TRACE[1:], start=1):
        data[name] = ("time", rec[:, j], {"units": units, "long_name": long_name})
    return xr.Dataset(data, coords={"time": ("time", rec[:, 0],
                                             {"units": "s", "long_name": "time since impact"})})


def simulate(impact: Impact, *, model: Model = BASELINE, theta: Sequence[float] | None = None,
             trace: bool = True, trace_stride: int = 1) -> ImpactResult:
    """Simulate one impact; with ``trace``, keep its time series as ``result.trace``."""
    row = impact_row(impact, model, theta)[None, :]
    outputs, traces = run_rows(row, model=model, t_max_s=impact.solver.t_max_s,
                               trace_rows=[0] if trace else [], trace_stride=trace_stride)
    values = {k: (v[0].item()) for k, v in outputs.items()}
    result = ImpactResult(**values, trace=traces[0] if trace else None)
    if result.trace is not None:
        result.trace.attrs.update({"model": model.name, "v0_mps": impact.v0_mps,
                                   "probe": impact.probe.name, "soil": impact.soil.name})
    return result


def simulate_batch(table: Mapping[str, object] | Sequence[Impact], *, base: Impact | None = None,
                   model: Model = BASELINE, t_max_s: float | None = None,
                   parallel: bool = True) -> dict[str, np.ndarray]:
    """Simulate many impacts in one parallel kernel call; one output row per impact.

    Parameters
    ----------
    table : columns by input name (``v0_mps`` [m/s], ``Cms`` [-], ... see
        :data:`penrisk.core.layout.INPUTS`, plus effect parameters ``effect.param``), arrays
        or scalars that broadcast; or a list of :class:`Impact`
    base : the impact that fills every column not in ``table``
    model : the model variant (effects switched on)
    t_max_s : give-up time [s]; default ``base.solver.t_max_s`` or 2 s
    parallel : run on numba's threads (``NUMBA_NUM_THREADS``); False for one thread

    Returns
    -------
    dict of 1-D arrays, one per name of :data:`penrisk.core.layout.OUTPUTS`.
    """
    if isinstance(table, Mapping):
        rows = rows_from_table(table, base, model)
    else:
        rows = np.stack([impact_row(i, model) for i in table]) if len(table) else np.empty((0, N_INPUTS))
        if t_max_s is None and len(table):
            t_max_s = table[0].solver.t_max_s
    if t_max_s is None:
        t_max_s = base.solver.t_max_s if base is not None else 2.0
    outputs, _ = run_rows(rows, model=model, t_max_s=t_max_s, parallel=parallel)
    return outputs
