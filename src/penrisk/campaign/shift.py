"""What the missing physics does to the landing risk: two results of one campaign, side by side.

>>> from penrisk.campaign.shift import risk_shift, format_shift
>>> shift = risk_shift("baseline.nc", "calibrated.nc", labels=("baseline", "with crust"))
>>> print(format_shift(shift))
>>> shift["delta_p_success"].sel(terrain="smooth")

Run one campaign config twice (with the baseline calibration and with the calibrated model,
e.g. ``penrisk run CFG --model baseline.toml`` and ``--model model.toml``), then hold the
two results against each other: per terrain (and design), P(success) with its 95 %
interval, the depth bandwidth (min, p1, p50, p99, max), the payload's p99 peak, and the
change in P(success) with its own interval.

The interval of the change combines the two results' own intervals by the MOVER rule
(Newcombe 1998, method 10; Zou & Donner 2008): with ``d = p_b - p_a``,
``low = d - sqrt((p_b - l_b)^2 + (u_a - p_a)^2)`` and ``high = d + sqrt((u_b - p_b)^2 +
(p_a - l_a)^2)``.  It needs the two results to be independent samples, which two runs of a
campaign are (the same seed gives common random numbers, and so a conservative interval).
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from penrisk.campaign.query import QueryError, query

_DEPTH = ("min", "p1", "p50", "p99", "max")


def _cells(answer: dict) -> dict:
    return {(c["terrain"], c["design"]): c for c in answer["cells"]}


def risk_shift(before, after, labels: tuple[str, str] = ("before", "after"),
               method: str = "wilson") -> xr.Dataset:
    """P(success) and the depth bandwidth of two results of one campaign, and their change.

    Parameters
    ----------
    before, after : result paths (``penrisk run``) or datasets, of the same campaign (same
        terrains, designs and success criteria)
    labels : names of the two results, e.g. ``("baseline", "calibrated")``
    method : binomial interval of each result (``"wilson"`` or ``"clopper-pearson"``)

    Returns
    -------
    xarray.Dataset
        On ``(result, cell)`` (``result`` = the two labels; ``cell`` = terrain x design,
        with coordinates ``terrain`` and ``design``): ``p_success``, ``p_success_low``,
        ``p_success_high`` [1], ``depth_min_m`` ... ``depth_max_m`` [m] (min, p1, p50,
        p99, max) and ``payload_p99_g`` [1, in units of standard gravity]; on ``cell``:
        ``delta_p_success`` (after - before) with ``delta_p_success_low`` and ``_high``.
    """
    qa, qb = query(before, method=method), query(after, method=method)
    if qa["success_criteria"] != qb["success_criteria"]:
        raise QueryError(f"the two results judge success differently ({qa['success_criteria']} "
                         f"against {qb['success_criteria']}): compare runs of one campaign")
    ca, cb = _cells(qa), _cells(qb)
    if list(ca) != list(cb):
        raise QueryError(f"the two results have other terrains or designs ({sorted(ca)} against "
                         f"{sorted(cb)}): compare runs of one campaign config")
    keys = list(ca)
    data = {}

    def per_result(fn):
        return np.array([[fn(c[k]) for k in keys] for c in (ca, cb)], dtype=float)

    data["p_success"] = per_result(lambda c: c["success"]["p"])
    data["p_success_low"] = per_result(lambda c: c["success"]["low"])
    data["p_success_high"] = per_result(lambda c: c["success"]["high"])
    data["n_samples"] = per_result(lambda c: c["n"])
    for k in _DEPTH:
        data[f"depth_{k}_m"] = per_result(lambda c, k=k: c["depth_m"][k])
    data["payload_p99_g"] = per_result(lambda c: c["payload_peak_g"]["p99"])
    p, lo, hi = data["p_success"], data["p_success_low"], data["p_success_high"]
    d = p[1] - p[0]
    d_lo = d - np.sqrt((p[1] - lo[1]) ** 2 + (hi[0] - p[0]) ** 2)
    d_hi = d + np.sqrt((hi[1] - p[1]) ** 2 + (p[0] - lo[0]) ** 2)

    attrs = {
        "p_success": ("1", "probability of landing success"),
        "p_success_low": ("1", "lower end of the 95 % interval of P(success)"),
        "p_success_high": ("1", "upper end of the 95 % interval of P(success)"),
        "n_samples": ("1", "samples in the cell"),
        "payload_p99_g": ("1", "99th percentile of the payload peak deceleration, in units "
                               "of standard gravity"),
    }
    for k in _DEPTH:
        attrs[f"depth_{k}_m"] = ("m", f"penetration depth, {k} over the cell's samples")
    ds = xr.Dataset(
        {name: (("result", "cell"), values, {"units": attrs[name][0],
                                              "long_name": attrs[name][1]})
         for name, values in data.items()},
        coords={"result": ("result", list(labels)),
                "terrain": ("cell", [t for t, _ in keys]),
                "design": ("cell", np.array([dd for _, dd in keys], dtype=np.int64))})
    ds["delta_p_success"] = ("cell", d, {"units": "1", "long_name": f"P(success) {labels[1]} "
                                         f"minus {labels[0]}"})
    ds["delta_p_success_low"] = ("cell", np.clip(d_lo, -1, 1), {
        "units": "1", "long_name": "lower end of the 95 % interval of the change (MOVER)"})
    ds["delta_p_success_high"] = ("cell", np.clip(d_hi, -1, 1), {
        "units": "1", "long_name": "upper end of the 95 % interval of the change (MOVER)"})
    ds.attrs.update({"campaign": qb["campaign"], "success_criteria": str(qb["success_criteria"]),
                     "confidence_interval": qb["confidence_interval"]})
    if len(set(ds["design"].values.tolist())) == 1:
        ds = ds.set_index(cell="terrain").rename(cell="terrain")
    return ds


def format_shift(shift: xr.Dataset) -> str:
    """A text table of :func:`risk_shift`: P(success) and depth bandwidth, before and after."""
    a, b = (str(x) for x in shift["result"].values)
    dim = "terrain" if "terrain" in shift.dims else "cell"
    lines = [f"what the model change does to the landing risk ({shift.attrs.get('campaign', '')}): "
             f"{a} -> {b}", ""]
    w = max([7] + [len(str(t)) for t in shift["terrain"].values])
    lines.append(f"{'terrain':<{w}}  {'P(success) ' + a:>22}  {'P(success) ' + b:>22}  "
                 f"{'change [95% CI]':>24}  depth p1..p99 [m] {a} -> {b}")
    for i in range(shift.sizes[dim]):
        cell = shift.isel({dim: i})
        name = str(cell["terrain"].values)
        if dim == "cell":
            name += f" (design {int(cell['design'])})"
        pa, pb = (float(cell["p_success"].values[j]) for j in (0, 1))
        d, dl, dh = (float(cell[v]) for v in ("delta_p_success", "delta_p_success_low",
                                              "delta_p_success_high"))
        flag = "" if dl <= 0 <= dh else "  *"
        depth = " -> ".join(f"{float(cell['depth_p1_m'].values[j]):.2f}..."
                            f"{float(cell['depth_p99_m'].values[j]):.2f}" for j in (0, 1))
        lines.append(f"{name:<{w}}  {_p(cell, 0):>22}  {_p(cell, 1):>22}  "
                     f"{d:+.3f} [{dl:+.3f}, {dh:+.3f}]{flag:3}  {depth}")
    lines += ["", "* the 95 % interval of the change excludes zero (MOVER interval from the two "
                  "results' own intervals)."]
    return "\n".join(lines)


def _p(cell, j) -> str:
    p, lo, hi = (float(cell[v].values[j]) for v in ("p_success", "p_success_low", "p_success_high"))
    if not math.isfinite(p):
        return "-"
    return f"{p:.3f} [{lo:.3f}, {hi:.3f}]"


__all__ = ["format_shift", "risk_shift"]
