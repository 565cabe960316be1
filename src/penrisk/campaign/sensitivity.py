"""Which uncertain input drives depth, payload g and success: Sobol' indices of one terrain.

For one terrain (and one design of the grid) of a campaign, the inputs are

- every global uncertain input (``impact.v0_mps``, ``probe.*``, ``limiter.*``, ...), with
  its own distribution (:meth:`Distribution.scipy`);
- every sampled parameter of the terrain's soil classes (``soils.CLASS.PARAM``); for a
  calibrated prior, whose parameters are correlated, the inputs are the independent
  standard normals of its Cholesky factor (``Cd`` is then ``Cd``'s own variation and
  ``Cms`` the part of ``Cms`` that does not follow ``Cd``);
- ``soil_class``, the choice of the soil class, when the terrain mixes several: a
  uniform(0, 1) number mapped to the class by the terrain's weights;
- ``rock``, the rock draw, when the terrain has rocks: a uniform(0, 1) number that
  decides whether the nose meets a rock and how large (Golombek-Rapp).

:func:`scipy.stats.sobol_indices` (Saltelli 2010 estimators) draws its ``n (d + 2)``
points in input space; each point is mapped back to the campaign's unit cube
(``u = F(x)``) and run through :func:`penrisk.campaign.engine.compute_chunk` itself, on a
one-cell copy of the config, given those points as its unit-cube rows, so the model and its
judgement are exactly the campaign's.  The indices are estimates: negative values and
totals above 1 are sampling noise; the bootstrap intervals (BCa, from the same
evaluations) say how much.  A soil class's parameters act only in the rows that drew
that class, so their indices include that interaction with ``soil_class``.

The engine is reused, not mirrored: :func:`evaluate_units` hands ``compute_chunk`` the
prepared unit-cube rows through its ``u`` argument.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import special, stats

from penrisk._util import did_you_mean
from penrisk.campaign.config import CampaignConfig
from penrisk.errors import InputError

OUTPUTS = ("depth_m", "payload_peak_g", "success")
"""The outputs whose variance is decomposed (success as 0/1)."""

_TINY = float(np.finfo(float).tiny)
_ONE_BELOW = float(np.nextafter(1.0, 0.0))


class SensitivityError(InputError):
    """A sensitivity run cannot start as asked; the message says why and what would work."""


@dataclass
class SensitivityInput:
    """One input of the analysis: its name, unit-cube column and distribution."""

    name: str
    dim: int  # column of the campaign's unit cube (Plan.dims)
    dist: object  # frozen scipy distribution (ppf and cdf)
    kind: str  # "input" | "effect" | "soil" | "prior" | "soil_class" | "rock"
    description: str = ""

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """The unit-cube coordinate of the values ``x`` (the inverse of the engine's ppf)."""
        x = np.asarray(x, dtype=float)
        if self.kind in ("soil_class", "rock"):
            u = x
        elif self.kind == "prior":
            u = special.ndtr(x)
        else:
            u = self.dist.cdf(x)
        # Keep the engine's inverse CDFs finite at the very ends of the cube.
        return np.clip(u, _TINY, _ONE_BELOW)


@dataclass
class SensitivityResult:
    """First-order and total Sobol' indices, ``[output, input]``, with 95 % intervals."""

    config: str
    terrain: str
    design: dict
    n: int
    evaluations: int
    inputs: list[SensitivityInput]
    outputs: tuple[str, ...]
    first_order: np.ndarray
    total_order: np.ndarray
    first_ci: np.ndarray | None  # [output, input, (low, high)]
    total_ci: np.ndarray | None
    output_mean: np.ndarray
    output_std: np.ndarray
    non_finite: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0
    seed: int = 0

    @property
    def input_names(self) -> list[str]:
        return [i.name for i in self.inputs]

    def constant(self, j: int) -> bool:
        """Output ``j`` did not vary: its indices are undefined (None in JSON)."""
        return not self.output_std[j] > 0

    def ranking(self, output: str) -> list[int]:
        """Input positions by decreasing total index for ``output``."""
        j = self.outputs.index(output)
        return sorted(range(len(self.inputs)), key=lambda i: -self.total_order[j, i])

    def index(self, output: str, name: str, which: str = "total") -> float:
        """One index: ``which`` is ``"total"`` or ``"first_order"``."""
        j, i = self.outputs.index(output), self.input_names.index(name)
        return float((self.total_order if which == "total" else self.first_order)[j, i])

    def to_dataset(self):
        """The indices as an :class:`xarray.Dataset` on ``output`` x ``input``: ``first_order``
        and ``total`` (NaN for an output that did not vary), their 95 % bounds where
        bootstrapped (``*_low``, ``*_high``), and each output's ``mean`` and ``std``."""
        import xarray as xr

        const = np.array([self.constant(j) for j in range(len(self.outputs))])
        mask = np.where(const[:, None], np.nan, 1.0)
        dims = ("output", "input")
        data = {"first_order": (dims, self.first_order * mask,
                                {"units": "1", "long_name": "first-order Sobol index"}),
                "total": (dims, self.total_order * mask,
                          {"units": "1", "long_name": "total Sobol index"})}
        if self.first_ci is not None:
            for name, ci in (("first_order", self.first_ci), ("total", self.total_ci)):
                for k, end in ((0, "low"), (1, "high")):
                    data[f"{name}_{end}"] = (dims, ci[:, :, k] * mask, {
                        "units": "1", "long_name": f"{end} end of the 95 % interval of the "
                                                   f"{name.replace('_', '-')} index"})
        data["output_mean"] = ("output", np.asarray(self.output_mean, dtype=float),
                               {"long_name": "mean of the output over the samples"})
        data["output_std"] = ("output", np.asarray(self.output_std, dtype=float),
                              {"long_name": "standard deviation of the output"})
        coords = {"output": ("output", np.array(self.outputs, dtype=str)),
                  "input": ("input", np.array(self.input_names, dtype=str),
                            {"long_name": "uncertain input"})}
        return xr.Dataset(data, coords=coords, attrs={
            "config": self.config, "terrain": self.terrain, "n": self.n,
            "evaluations": self.evaluations, "seed": self.seed,
            "method": "scipy.stats.sobol_indices (Saltelli 2010)"})

    def to_dict(self) -> dict:
        indices = {}
        for j, out in enumerate(self.outputs):
            per = {}
            const = self.constant(j)
            for i in self.ranking(out):
                entry = {"first_order": None if const else float(self.first_order[j, i]),
                         "total": None if const else float(self.total_order[j, i])}
                if self.first_ci is not None and not const:
                    entry["first_order_ci95"] = [float(v) for v in self.first_ci[j, i]]
                    entry["total_ci95"] = [float(v) for v in self.total_ci[j, i]]
                per[self.inputs[i].name] = entry
            indices[out] = per
        return {
            "config": self.config, "terrain": self.terrain, "design": self.design,
            "n": self.n, "evaluations": self.evaluations, "seed": self.seed,
            "seconds": round(self.seconds, 3),
            "method": "scipy.stats.sobol_indices (Saltelli 2010)" +
                      ("; 95 % BCa bootstrap intervals" if self.first_ci is not None else ""),
            "inputs": {i.name: i.description for i in self.inputs},
            "outputs": {out: {"mean": float(self.output_mean[j]), "std": float(self.output_std[j])}
                        for j, out in enumerate(self.outputs)},
            "non_finite_replaced": dict(self.non_finite),
            "indices": indices,
        }

    def table(self) -> str:
        """A readable table per output, the inputs ranked by total index."""
        width = max([len(i.name) for i in self.inputs] + [12])
        design = ", ".join(f"{k} = {v:g}" for k, v in self.design.items()) or "(none)"
        ci = self.first_ci is not None
        lines = [f"Sobol' indices of {self.config}, terrain {self.terrain}, design {design}",
                 f"n = {self.n}: {self.evaluations} impacts, {self.seconds:.1f} s; "
                 f"{len(self.inputs)} inputs" + ("; [95 % bootstrap interval]" if ci else "")]
        for name, count in self.non_finite.items():
            lines.append(f"note: {count} non-finite values of {name} replaced by its median")
        for j, out in enumerate(self.outputs):
            lines.append("")
            lines.append(f"{out}: mean {self.output_mean[j]:.4g}, std {self.output_std[j]:.4g}")
            if self.constant(j):
                lines.append("  constant over all evaluations: indices undefined")
                continue
            band = "  [  low,  high]" if ci else ""
            lines.append(f"  {'input':<{width}}  {'total':>7}{band}  {'first':>7}{band}")
            for i in self.ranking(out):
                row = f"  {self.inputs[i].name:<{width}}  {self.total_order[j, i]:7.3f}"
                if ci:
                    row += _band(self.total_ci[j, i])
                row += f"  {self.first_order[j, i]:7.3f}"
                if ci:
                    row += _band(self.first_ci[j, i])
                lines.append(row)
        return "\n".join(lines)


def _band(ci) -> str:
    lo, hi = ci
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return "  [   n/a     ]"  # a degenerate bootstrap: the index is the same in every resample
    return f"  [{lo:5.2f}, {hi:5.2f}]"


def _terrain_name(cfg: CampaignConfig, terrain: str | None) -> str:
    if terrain is None:
        return next(iter(cfg.terrains))
    if terrain not in cfg.terrains:
        raise SensitivityError(f"terrain {terrain!r}{did_you_mean(terrain, cfg.terrains)} is not in "
                               f"{cfg.path}; its terrains: {', '.join(cfg.terrains)}")
    return terrain


def _design(cfg: CampaignConfig, design: int) -> dict:
    designs = cfg.designs
    if isinstance(design, bool) or not isinstance(design, (int, np.integer)) or \
            not 0 <= design < len(designs):
        raise SensitivityError(f"design {design!r} does not exist: {cfg.path} has {len(designs)} "
                               f"design(s), numbered 0..{len(designs) - 1}")
    return designs[design]


def cell_config(cfg: CampaignConfig, terrain: str | None = None, design: int = 0) -> CampaignConfig:
    """A copy of ``cfg`` with one cell, the chosen terrain and design: every row is in it."""
    name = _terrain_name(cfg, terrain)
    chosen = _design(cfg, design)
    return dataclasses.replace(cfg, terrains={name: cfg.terrains[name]},
                               design={k: [v] for k, v in chosen.items()})


def sensitivity_inputs(cfg: CampaignConfig, terrain: str | None = None) -> list[SensitivityInput]:
    """The uncertain inputs of a terrain, in the order of the campaign's unit cube."""
    from penrisk.campaign.engine import Plan

    name = _terrain_name(cfg, terrain)
    t = cfg.terrains[name]
    plan = Plan(cell_config(cfg, name))
    inputs = []
    for k in plan.global_inputs:
        d = cfg.inputs[k]
        inputs.append(SensitivityInput(k, plan.dim(k), d.scipy(), "input", d.describe()))
    for k in plan.model_inputs:
        d = cfg.model_dists[k]
        inputs.append(SensitivityInput(k, plan.dim(f"model.{k}"), d.scipy(), "effect",
                                       d.describe()))
    active = [s for s in cfg.soils if t.soil_weights.get(s, 0.0) > 0]
    if len(active) > 1:
        mix = ", ".join(f"{s} {t.soil_weights[s]:g}" for s in active)
        inputs.append(SensitivityInput("soil_class", plan.dim("soil_class"), stats.uniform(0, 1),
                                       "soil_class", f"uniform(0, 1) mapped to the soil class by "
                                                     f"weight ({mix})"))
    for s in active:
        sc = cfg.soils[s]
        for p, d in (*sc.dists.items(), *sc.effect_dists.items()):
            if not d.is_fixed:
                key = f"soils.{s}.{p}"
                inputs.append(SensitivityInput(key, plan.dim(key), d.scipy(), "soil", d.describe()))
        for j, p in enumerate(sc.prior_params):
            key = f"soils.{s}.{p}"
            what = (f"calibrated prior {sc.prior_source}: standard normal z{j + 1} of its "
                    "Cholesky factor (truncated to the bounds)")
            if j:
                what += (f" (the part of {p} in the fitted coordinates independent of "
                         f"{', '.join(sc.prior_params[:j])})")
            inputs.append(SensitivityInput(key, plan.dim(key), stats.norm(0, 1), "prior", what))
    if t.rock_abundance > 0:
        inputs.append(SensitivityInput("rock", plan.dim("rock"), stats.uniform(0, 1), "rock",
                                       f"uniform(0, 1) rock draw (Golombek-Rapp, k = "
                                       f"{t.rock_abundance:g})"))
    return inputs


def evaluate_units(cell: CampaignConfig, u: np.ndarray, *, parallel: bool = True,
                   chunk_size: int | None = None, progress=None) -> dict[str, np.ndarray]:
    """Run given unit-cube rows ``u`` (shape ``(N, len(Plan(cell).dims))``) of a one-cell config.

    This is :func:`~penrisk.campaign.engine.compute_chunk` with the sampler's rows replaced
    by ``u``: in a one-cell config the row index picks nothing else.
    """
    from penrisk.campaign.engine import Plan, compute_chunk

    if cell.n_cells != 1:
        raise ValueError(f"evaluate_units needs a one-cell config (cell_config), got {cell.n_cells} cells")
    plan = Plan(cell)
    u = np.ascontiguousarray(u, dtype=float)
    if u.ndim != 2 or u.shape[1] != len(plan.dims):
        raise ValueError(f"u must have shape (N, {len(plan.dims)}), got {u.shape}")
    size = chunk_size or cell.chunk_size
    parts = []
    for i0 in range(0, len(u), size):
        i1 = min(len(u), i0 + size)
        parts.append(compute_chunk(cell, i0, i1, parallel=parallel, plan=plan, u=u[i0:i1]))
        if progress is not None:
            progress.update(i1 - i0)
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def _check_n(n) -> None:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2 or n & (n - 1):
        near = 2 ** max(1, round(math.log2(n))) if isinstance(n, (int, np.integer)) and n > 0 else 1024
        raise SensitivityError(f"n = {n!r} must be a power of 2 >= 2 (scipy.stats.sobol_indices), "
                               f"e.g. {near}")


def sobol_sensitivity(cfg: CampaignConfig, terrain: str | None = None, n: int = 1024, *,
                      design: int = 0, seed: int | None = None, bootstrap: bool = True,
                      n_resamples: int = 199, parallel: bool = True,
                      progress: bool = False) -> SensitivityResult:
    """First-order and total Sobol' indices of depth, payload g and success for a terrain.

    Parameters
    ----------
    cfg : the campaign
    terrain : terrain name; default the first
    n : base sample size, a power of 2; the model runs ``n (d + 2)`` times for ``d`` inputs
    design : index into ``cfg.designs`` (the design grid); default the first
    seed : seed of the Sobol' points; default the campaign's
    bootstrap : add 95 % BCa bootstrap intervals (``SobolResult.bootstrap``)
    n_resamples : bootstrap resamples
    parallel : run the kernel on numba's threads
    progress : show a progress bar
    """
    from penrisk.campaign.engine import Plan

    _check_n(n)
    name = _terrain_name(cfg, terrain)
    chosen = _design(cfg, design)
    cell = cell_config(cfg, name, design)
    inputs = sensitivity_inputs(cfg, name)
    if not inputs:
        raise SensitivityError(f"terrain {name!r} of {cfg.path} has no uncertain input: every "
                               "input is fixed, so there is no variance to decompose")
    n_dims = len(Plan(cell).dims)
    total = n * (len(inputs) + 2)
    seed = cfg.seed if seed is None else int(seed)

    from penrisk.io.progress import compile_notice, progress_bar
    compile_notice(cell.model, enabled=progress)
    bar = progress_bar(total, f"sensitivity {name}", enabled=progress)
    non_finite: dict[str, int] = {}
    evals: list[np.ndarray] = []

    def func(x):
        x = np.asarray(x, dtype=float)
        u = np.full((x.shape[1], n_dims), 0.5)  # columns no input of this terrain reads
        for k, inp in enumerate(inputs):
            u[:, inp.dim] = inp.to_unit(x[k])
        out = evaluate_units(cell, u, parallel=parallel, progress=bar)
        ys = []
        for key in OUTPUTS:
            y = np.asarray(out[key], dtype=float)
            bad = ~np.isfinite(y)
            if bad.any():
                # sobol_indices needs finite values; such a sample fails `success` anyway.
                non_finite[key] = non_finite.get(key, 0) + int(bad.sum())
                y = np.where(bad, np.median(y[~bad]) if (~bad).any() else 0.0, y)
            ys.append(y)
        evals.append(np.stack(ys))
        return evals[-1].copy()  # sobol_indices centres what it gets, in place

    t0 = time.perf_counter()
    try:
        res = stats.sobol_indices(func=func, n=n, dists=[i.dist for i in inputs],
                                  rng=np.random.default_rng([seed, 5_000_011]))
    finally:
        if bar is not None:
            bar.close()
    # Every evaluation (A, B and the mixed AB points) is a draw from the input distribution.
    ys = np.concatenate(evals, axis=1)
    mean, std = ys.mean(axis=1), ys.std(axis=1)
    first_ci = total_ci = None
    if bootstrap:
        with np.errstate(divide="ignore", invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a constant output has a degenerate bootstrap
            boot = res.bootstrap(confidence_level=0.95, n_resamples=n_resamples)
        first_ci = np.stack([np.atleast_2d(boot.first_order.confidence_interval.low),
                             np.atleast_2d(boot.first_order.confidence_interval.high)], axis=-1)
        total_ci = np.stack([np.atleast_2d(boot.total_order.confidence_interval.low),
                             np.atleast_2d(boot.total_order.confidence_interval.high)], axis=-1)
    seconds = time.perf_counter() - t0
    return SensitivityResult(
        config=str(cfg.path), terrain=name, design=dict(chosen), n=int(n), evaluations=total,
        inputs=inputs, outputs=OUTPUTS, first_order=np.atleast_2d(res.first_order),
        total_order=np.atleast_2d(res.total_order), first_ci=first_ci, total_ci=total_ci,
        output_mean=mean, output_std=std, non_finite=non_finite, seconds=seconds, seed=seed)


__all__ = ["OUTPUTS", "SensitivityError", "SensitivityInput", "SensitivityResult", "cell_config",
           "evaluate_units", "sensitivity_inputs", "sobol_sensitivity"]
