"""Monte Carlo campaign configs (TOML): read, validate before any compute, describe.

A campaign names the probe and limiter (a preset plus overrides), gravity, the mission's
success criteria, the uncertain inputs as distributions, the soil classes, the terrains
(a soil mix and a rock abundance each), an optional design grid, and the run settings::

    [campaign]
    name = "mml_mars_reference"
    samples = 100000          # total over terrains and designs
    seed = 1
    sampler = "random"        # random | lhs | sobol
    chunk_size = 10000
    replicates = 16           # sobol only: randomised replicates for the intervals

    [probe]                   # preset, then any probe field (number or distribution)
    preset = "mml"
    [limiter]                 # any limiter field; or `limiter = "none"` under [probe]
    f_lim_N = 24500.0
    [impact]
    v0_mps = {dist = "uniform", low = 40.0, high = 60.0}
    [solver]
    dt_s = 1e-5               # or depth_tol_m = 1e-6: a step per sample for that accuracy

    [success]
    depth_min_m = 0.3
    depth_max_m = 0.85
    payload_max_g = 300.0
    no_bottoming = true

    [soils.loose]             # a soil class: a preset and distributions of its fields
    preset = "mars-dem"
    Cms = {dist = "lognormal", median = 60.0, sigma = 0.3}
    [soils.lab_fit]           # or a calibrated prior (penrisk calibrate --export-prior)
    prior = "priors/wf34.toml"

    [terrains.smooth]
    soils = {loose = 1.0}
    rock_abundance = 0.0

    [design]                  # optional grid over design choices
    "limiter.f_lim_N" = [20000.0, 24500.0, 30000.0]

Every error names the file and the key, and suggests the closest valid key.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from penrisk._util import did_you_mean, read_toml
from penrisk.campaign.distributions import Distribution, DistributionError, parse_distribution, support
from penrisk.errors import InputError
from penrisk.parameters import LoadLimiter, Probe, Soil, Solver
from penrisk.presets import PROBES, SOILS


class CampaignConfigError(InputError):
    """A campaign config is invalid; the message names the file and the key."""


SAMPLERS = ("random", "lhs", "sobol")

PROBE_KEYS = ("m_prim_kg", "m_payload_kg", "diameter_m", "body_length_m", "nose_length_m",
              "ogive_radius_m", "gravity_mps2")
LIMITER_KEYS = ("f_lim_N", "k_ll_Npm", "stroke_m", "k_stop_Npm", "guard_m")
IMPACT_KEYS = ("v0_mps", "gravity_mps2", "rock_density_kgm3", "rock_bluntness")
SOLVER_KEYS = ("dt_s", "t_max_s", "depth_tol_m")
SOIL_KEYS = ("rho_kgm3", "E_Pa", "nu", "mu", "phi_deg", "K0", "Cd", "Cms")
CAMPAIGN_KEYS = ("name", "description", "samples", "seed", "sampler", "chunk_size",
                 "replicates", "rock_min_diameter_m")
SUCCESS_KEYS = ("depth_min_m", "depth_max_m", "payload_max_g", "no_bottoming")
TERRAIN_KEYS = ("soils", "rock_abundance", "description")
TOP_KEYS = ("campaign", "probe", "limiter", "impact", "solver", "success", "soils", "terrains",
            "design")

# Physical ranges an input's distribution must stay inside: (low, high, inclusive low).
_RANGES = {
    "nu": (0.0, 0.5, True), "mu": (0.0, math.inf, True), "phi_deg": (0.0, 90.0, True),
    "K0": (0.0, math.inf, True), "Cd": (0.0, math.inf, True), "Cms": (0.0, math.inf, True),
    "gravity_mps2": (0.0, math.inf, True), "guard_m": (0.0, math.inf, True),
    "stroke_m": (0.0, math.inf, True), "nose_length_m": (0.0, math.inf, True),
    "ogive_radius_m": (0.0, math.inf, True),
}


@dataclass
class SoilClass:
    """A soil class: fixed base values plus distributions, or a calibrated prior."""

    name: str
    base: Soil
    dists: dict[str, Distribution] = field(default_factory=dict)
    prior_params: tuple[str, ...] = ()
    prior_mean_log: np.ndarray | None = None
    prior_chol_log: np.ndarray | None = None
    prior_source: str = ""

    @property
    def sampled(self) -> list[str]:
        return [k for k, d in self.dists.items() if not d.is_fixed] + list(self.prior_params)


@dataclass
class Terrain:
    name: str
    soil_weights: dict[str, float]
    rock_abundance: float
    description: str = ""


@dataclass
class Success:
    depth_min_m: float
    depth_max_m: float
    payload_max_g: float
    no_bottoming: bool = True


@dataclass
class CampaignConfig:
    """A validated campaign: everything the runner needs, and the text it came from."""

    path: Path
    text: str
    name: str
    description: str
    samples: int
    seed: int
    sampler: str
    chunk_size: int
    replicates: int
    rock_min_diameter_m: float
    probe: Probe
    solver: Solver
    inputs: dict[str, Distribution]  # dotted name -> distribution (probe/limiter/impact/solver)
    success: Success
    soils: dict[str, SoilClass]
    terrains: dict[str, Terrain]
    design: dict[str, list[float]]

    @property
    def hash(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()

    @property
    def designs(self) -> list[dict[str, float]]:
        """Every design of the grid, as ``{dotted name: value}``; one empty design if none."""
        if not self.design:
            return [{}]
        keys = list(self.design)
        return [dict(zip(keys, combo)) for combo in itertools.product(*self.design.values())]

    @property
    def n_cells(self) -> int:
        return len(self.terrains) * len(self.designs)

    def with_overrides(self, samples: int | None = None, seed: int | None = None) -> "CampaignConfig":
        return dataclasses.replace(self, samples=self.samples if samples is None else samples,
                                   seed=self.seed if seed is None else seed)


def load_campaign(path: str | Path) -> CampaignConfig:
    """Read and validate a campaign TOML file; raise :class:`CampaignConfigError`."""
    path = Path(path)
    data = read_toml(path, CampaignConfigError, "campaign config")
    text = path.read_text()
    try:
        return _parse(path, text, data)
    except (CampaignConfigError, DistributionError) as exc:
        raise CampaignConfigError(f"{path}: {exc}") from None


def _keys(table, valid, where):
    if not isinstance(table, dict):
        raise CampaignConfigError(f"[{where}] must be a table, got {table!r}")
    for k in table:
        if k not in valid:
            raise CampaignConfigError(f"unknown key {where}.{k}{did_you_mean(k, valid)}; valid "
                                      f"keys in [{where}]: {', '.join(valid)}")


def _require(table, key, where):
    if key not in table:
        raise CampaignConfigError(f"missing key {where}.{key}")
    return table[key]


def _int(value, where, minimum):
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise CampaignConfigError(f"{where} = {value!r} must be an integer >= {minimum}")
    return value


def _num(value, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CampaignConfigError(f"{where} = {value!r} must be a finite number")
    return float(value)


def _dist(spec, name, where):
    d = parse_distribution(spec, where)
    lo, hi = support(d)
    low, high, _ = _RANGES.get(name, (0.0, math.inf, False))
    positive = name not in _RANGES
    if lo < low or hi > high or (positive and lo <= 0.0):
        rng = f"(0, {high:g})" if positive else f"[{low:g}, {high:g}]"
        raise CampaignConfigError(f"{where} = {d.describe()} can give values outside the "
                                  f"physical range {rng} of {name}; use a truncated or bounded "
                                  "distribution")
    return d


def _parse(path: Path, text: str, data: dict) -> CampaignConfig:
    _keys(data, TOP_KEYS, "top level")
    camp = data.get("campaign", {})
    _keys(camp, CAMPAIGN_KEYS, "campaign")
    name = str(camp.get("name", path.stem))
    samples = _int(_require(camp, "samples", "campaign"), "campaign.samples", 1)
    seed = _int(_require(camp, "seed", "campaign"), "campaign.seed", 0)
    sampler = camp.get("sampler", "random")
    if sampler not in SAMPLERS:
        raise CampaignConfigError(f"campaign.sampler = {sampler!r}{did_you_mean(str(sampler), SAMPLERS)}"
                                  f"; one of {', '.join(SAMPLERS)}")
    chunk_size = _int(camp.get("chunk_size", 10000), "campaign.chunk_size", 1)
    replicates = _int(camp.get("replicates", 16), "campaign.replicates", 2)
    rock_min = _num(camp.get("rock_min_diameter_m", 0.05), "campaign.rock_min_diameter_m")

    # ---- probe, limiter, impact, solver: fixed values and distributions
    probe_t = dict(data.get("probe", {}))
    _keys(probe_t, ("preset", "limiter") + PROBE_KEYS, "probe")
    preset = probe_t.pop("preset", "lab")
    if preset not in PROBES:
        raise CampaignConfigError(f"probe.preset = {preset!r}{did_you_mean(str(preset), PROBES)}; "
                                  f"shipped probes: {', '.join(PROBES)}")
    probe = PROBES[preset]
    rigid = probe_t.pop("limiter", None)
    if rigid is not None and rigid != "none":
        raise CampaignConfigError(f"probe.limiter = {rigid!r}: the only value is \"none\" "
                                  "(a rigid payload); set limiter fields under [limiter]")
    inputs: dict[str, Distribution] = {}
    for section, keys, table in (("probe", PROBE_KEYS, probe_t),
                                 ("limiter", LIMITER_KEYS, data.get("limiter", {})),
                                 ("impact", IMPACT_KEYS, data.get("impact", {})),
                                 ("solver", SOLVER_KEYS, data.get("solver", {}))):
        if section != "probe":
            _keys(table, keys, section)
        for k, spec in table.items():
            inputs[f"{section}.{k}"] = _dist(spec, k, f"{section}.{k}")
    if rigid == "none":
        if data.get("limiter"):
            raise CampaignConfigError("probe.limiter = \"none\" together with a [limiter] table: "
                                      "choose one")
        probe = dataclasses.replace(probe, limiter=None)
    for k in ("solver.t_max_s", "solver.depth_tol_m"):
        if k in inputs and not inputs[k].is_fixed:
            raise CampaignConfigError(f"{k} must be a fixed number, not a distribution")
    solver = Solver(**{k.split(".")[1]: inputs.pop(k).params["value"]
                       for k in ("solver.dt_s", "solver.t_max_s", "solver.depth_tol_m")
                       if k in inputs and inputs[k].is_fixed})
    if "impact.v0_mps" not in inputs:
        raise CampaignConfigError("missing key impact.v0_mps (a number or a distribution)")

    # ---- success criteria
    succ = _require(data, "success", "top level") if "success" in data else None
    if succ is None:
        raise CampaignConfigError("missing table [success] (depth_min_m, depth_max_m, payload_max_g)")
    _keys(succ, SUCCESS_KEYS, "success")
    success = Success(
        depth_min_m=_num(_require(succ, "depth_min_m", "success"), "success.depth_min_m"),
        depth_max_m=_num(_require(succ, "depth_max_m", "success"), "success.depth_max_m"),
        payload_max_g=_num(_require(succ, "payload_max_g", "success"), "success.payload_max_g"),
        no_bottoming=bool(succ.get("no_bottoming", True)),
    )
    if not success.depth_min_m < success.depth_max_m:
        raise CampaignConfigError(f"success depth window [{success.depth_min_m:g}, "
                                  f"{success.depth_max_m:g}] m is empty or inverted: "
                                  "depth_min_m must be below depth_max_m")
    if success.payload_max_g <= 0:
        raise CampaignConfigError(f"success.payload_max_g = {success.payload_max_g:g} must be > 0")

    # ---- soil classes
    soils_t = _require(data, "soils", "top level") if "soils" in data else None
    if not soils_t:
        raise CampaignConfigError("missing table [soils.NAME]: define at least one soil class")
    soils = {n: _soil_class(n, t, path) for n, t in soils_t.items()}

    # ---- terrains
    terr_t = data.get("terrains")
    if not terr_t:
        raise CampaignConfigError("missing table [terrains.NAME]: define at least one terrain")
    terrains = {}
    for tname, t in terr_t.items():
        where = f"terrains.{tname}"
        _keys(t, TERRAIN_KEYS, where)
        mix = _require(t, "soils", where)
        if isinstance(mix, str):
            mix = {mix: 1.0}
        if not isinstance(mix, dict) or not mix:
            raise CampaignConfigError(f"{where}.soils must name soil classes with weights, e.g. "
                                      "{loose = 0.7, crusty = 0.3}")
        weights = {}
        for s, w in mix.items():
            if s not in soils:
                raise CampaignConfigError(f"{where}.soils names unknown soil class {s!r}"
                                          f"{did_you_mean(s, soils)}; defined: {', '.join(soils)}")
            w = _num(w, f"{where}.soils.{s}")
            if w < 0:
                raise CampaignConfigError(f"{where}.soils.{s} = {w:g} must be >= 0")
            weights[s] = w
        total = sum(weights.values())
        if total <= 0:
            raise CampaignConfigError(f"{where}.soils weights sum to 0")
        k = _num(t.get("rock_abundance", 0.0), f"{where}.rock_abundance")
        if not 0.0 <= k < 1.0:
            raise CampaignConfigError(f"{where}.rock_abundance = {k:g} must be in [0, 1) "
                                      "(fraction of area covered by rocks)")
        terrains[tname] = Terrain(tname, {s: w / total for s, w in weights.items()}, k,
                                  str(t.get("description", "")))

    # ---- design grid
    design = {}
    for k, values in data.get("design", {}).items():
        valid = [f"probe.{x}" for x in PROBE_KEYS] + [f"limiter.{x}" for x in LIMITER_KEYS] + \
                [f"impact.{x}" for x in IMPACT_KEYS if x != "v0_mps"]
        if k not in valid:
            raise CampaignConfigError(f"unknown key design.{k}{did_you_mean(k, valid)}; a design "
                                      f"may sweep: {', '.join(valid)}")
        if not isinstance(values, list) or not values:
            raise CampaignConfigError(f"design.{k} must be a non-empty list of numbers")
        for v in values:
            _dist(v, k.split(".")[1], f"design.{k}")
        if k in inputs:
            raise CampaignConfigError(f"design.{k} is also set in [{k.split('.')[0]}]: give it in one place")
        if k == "probe.gravity_mps2" and "impact.gravity_mps2" in inputs:
            raise CampaignConfigError("design.probe.gravity_mps2 and impact.gravity_mps2 both set "
                                      "gravity: give it in one place")
        if k.startswith("limiter.") and probe.limiter is None:
            raise CampaignConfigError(f"design.{k} sweeps a limiter field, but probe.limiter = \"none\"")
        design[k] = [float(v) for v in values]

    cfg = CampaignConfig(path=path, text=text, name=name, description=str(camp.get("description", "")),
                         samples=samples, seed=seed, sampler=sampler, chunk_size=chunk_size,
                         replicates=replicates, rock_min_diameter_m=rock_min, probe=probe,
                         solver=solver, inputs=inputs, success=success, soils=soils,
                         terrains=terrains, design=design)
    _check_probe(cfg)
    return cfg


def _soil_class(name: str, t: dict, path: Path) -> SoilClass:
    where = f"soils.{name}"
    if not isinstance(t, dict):
        raise CampaignConfigError(f"[{where}] must be a table")
    if "prior" in t:
        _keys(t, ("prior", "description"), where)
        return _prior_class(name, path.parent / str(t["prior"]), where)
    _keys(t, ("preset", "description") + SOIL_KEYS, where)
    preset = t.get("preset")
    if preset is None:
        raise CampaignConfigError(f"missing key {where}.preset (one of {', '.join(SOILS)}), or "
                                  f"give {where}.prior = \"FILE.toml\" from calibrate --export-prior")
    if preset not in SOILS:
        raise CampaignConfigError(f"{where}.preset = {preset!r}{did_you_mean(str(preset), SOILS)}; "
                                  f"shipped soils: {', '.join(SOILS)}")
    dists = {k: _dist(v, k, f"{where}.{k}") for k, v in t.items() if k in SOIL_KEYS}
    base = SOILS[preset]
    return SoilClass(name, dataclasses.replace(base, name=name), dists)


def _prior_class(name: str, prior_path: Path, where: str) -> SoilClass:
    """A soil class from ``calibrate --export-prior``: fitted values and covariance in log space."""
    try:
        d = read_toml(prior_path, CampaignConfigError, "file")
    except CampaignConfigError as exc:
        raise CampaignConfigError(f"{where}.prior: {exc}") from None
    try:
        soil_t, prior = d["soil"], d["prior"]
        params = tuple(prior["params"])
        mean = np.asarray(prior["mean_log"], dtype=float)
        cov = np.asarray(prior["cov_log"], dtype=float)
    except (KeyError, TypeError, ValueError) as exc:
        raise CampaignConfigError(f"{where}.prior: {prior_path} lacks [soil] or [prior] with params, "
                                  f"mean_log, cov_log ({exc})") from None
    bad = [p for p in params if p not in ("Cd", "Cms")]
    if bad:
        raise CampaignConfigError(f"{where}.prior: {prior_path}: can only sample Cd and Cms, got {bad}")
    if mean.shape != (len(params),) or cov.shape != (len(params), len(params)):
        raise CampaignConfigError(f"{where}.prior: {prior_path}: mean_log must have {len(params)} "
                                  f"values and cov_log be {len(params)}x{len(params)}")
    try:
        chol = np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        raise CampaignConfigError(f"{where}.prior: {prior_path}: cov_log is not positive definite") from None
    fields = {k: soil_t[k] for k in soil_t if k in SOIL_KEYS}
    try:
        base = Soil(name=name, Cd=float(np.exp(mean[params.index("Cd")])) if "Cd" in params else float(fields.pop("Cd")),
                    Cms=float(np.exp(mean[params.index("Cms")])) if "Cms" in params else float(fields.pop("Cms")),
                    **{k: float(v) for k, v in fields.items() if k not in ("Cd", "Cms")},
                    source=f"calibrated prior {prior_path}")
        base.validate(where)
    except (TypeError, KeyError, ValueError) as exc:
        raise CampaignConfigError(f"{where}.prior: {prior_path}: [soil] {exc}") from None
    return SoilClass(name, base, {}, params, mean, chol, str(prior_path))


def _check_probe(cfg: CampaignConfig) -> None:
    """The fixed probe must be valid with every design applied."""
    for design in cfg.designs:
        probe = cfg.probe
        for k, v in design.items():
            section, f = k.split(".")
            if section == "probe":
                probe = dataclasses.replace(probe, **{f: v})
            elif section == "limiter":
                probe = dataclasses.replace(probe, limiter=dataclasses.replace(probe.limiter, **{f: v}))
        for k, d in cfg.inputs.items():
            section, f = k.split(".")
            if d.is_fixed and section == "probe":
                probe = dataclasses.replace(probe, **{f: d.params["value"]})
            elif d.is_fixed and section == "limiter":
                if probe.limiter is None:
                    raise CampaignConfigError(f"{k} is set but probe.limiter = \"none\"")
                probe = dataclasses.replace(probe, limiter=dataclasses.replace(probe.limiter, **{f: d.params["value"]}))
        try:
            probe.validate()
        except InputError as exc:
            raise CampaignConfigError(f"probe with design {design or '(none)'}: {exc}") from None


__all__ = ["CampaignConfig", "CampaignConfigError", "SoilClass", "Terrain", "Success",
           "load_campaign", "LoadLimiter"]
