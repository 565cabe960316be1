"""From unit-cube rows to landing outcomes: one chunk of a campaign, on arrays.

Row ``i`` of a campaign is assigned a cell (a terrain and a design) by ``i % n_cells``, so
every prefix of the sample sequence covers all cells evenly; its unit-cube point gives its
uncertain inputs (by inverse CDF), its soil class (by the terrain's weights) and its rock
(Golombek-Rapp, :mod:`penrisk.terrain.rocks`).  The kernel then runs the chunk in one call.
Everything here is a function of the config and the row index, never of the chunk.
On layered terrains (:mod:`penrisk.campaign.profiles`) the rows of a chunk are run in
groups, one per kernel variant (number of layers); homogeneous ground keeps its kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from penrisk.campaign.config import PLANAR_INPUTS, CampaignConfig, off_vertical_inputs
from penrisk.campaign.profiles import (HOMOGENEOUS, Profiles, is_layered, profile_dims,
                                       sample_profiles)
from penrisk.campaign.sampling import UnitSampler
from penrisk.core.layout import DT, INPUTS
from penrisk.core.quantities import SCHEMA, attrs as quantity_attrs
from penrisk.core.relations import hard_stop_stiffness, jaky_k0, jaky_phi_deg
from penrisk.core.stability import SAFETY
from penrisk.effects.registry import Model
from penrisk.parameters import Impact
from penrisk.rows import probe_columns, rows_from_table, strata_stable_dt
from penrisk.simulate import run_rows
from penrisk.terrain.rocks import RockField

RESULT_VARIABLES = ("depth_m", "payload_peak_g", "nose_peak_g", "crush_mm", "t_stop_s",
                    "exposed_length_m", "payload_pulse_s", "bottomed", "timed_out", "diverged",
                    "n_steps", "dt_min_s", "dt_max_s", "tolerance_missed")
"""The impact results a campaign keeps per sample: the landing's, and the steps each took
(on a fixed step ``dt_min_s == dt_max_s`` is the step; ``tolerance_missed`` flags a sample
whose steps could not meet the tolerances)."""

FAILURE_MODES = ("none", "too_shallow", "too_deep", "over_g", "bottomed", "rock_hit", "numerical",
                 "too_shallow_on_ice", "tilted", "ricochet")
"""Codes of ``failure_mode``, one per sample, the first that applies in the order
numerical (timed out or diverged), rock_hit (failed after meeting a rock at least as wide
as the probe), too_shallow_on_ice (too shallow, stopped at or below an ice table: the
finer cause of too_shallow on icy ground, where the limiter usually bottoms too), bottomed,
over_g, too_shallow, too_deep; on off-vertical campaigns (docs/model/planar.md) ricochet
(the nose left the ground again) comes after rock_hit, and tilted (at rest more than
``success.tilt_max_deg`` from vertical) after over_g; ``none`` is a success.  Codes are
appended, never renumbered, so results written before a mode existed read the same."""

PLANAR_RESULT_VARIABLES = ("tilt_deg", "lateral_m", "path_length_m", "payload_lateral_peak_g",
                           "payload_angular_peak_radps2", "ricochet")
"""What an off-vertical campaign keeps per sample besides :data:`RESULT_VARIABLES`."""

# config name -> kernel column
_COLUMN = {f"probe.{k}": k for k in ("m_prim_kg", "m_payload_kg", "diameter_m", "body_length_m",
                                     "nose_length_m", "ogive_radius_m")}
_COLUMN.update({f"limiter.{k}": k for k in ("f_lim_N", "k_ll_Npm", "stroke_m", "k_stop_Npm", "guard_m")})
_COLUMN.update({"impact.v0_mps": "v0_mps", "impact.gravity_mps2": "gravity_mps2",
                "probe.gravity_mps2": "gravity_mps2", "impact.rock_bluntness": "rock_bluntness"})
# the angles of an off-vertical impact: not kernel columns, read by the planar model
_COLUMN.update({k: k.split(".")[1] for k in PLANAR_INPUTS})

@dataclass
class Plan:
    """Which unit-cube dimension feeds which input, for one campaign config."""

    cfg: CampaignConfig
    dims: list[str] = field(default_factory=list)

    def __post_init__(self):
        c = self.cfg
        self.global_inputs = sorted(k for k, d in c.inputs.items() if not d.is_fixed)
        self.model_inputs = sorted(c.model_dists)
        self.dims = list(self.global_inputs) + [f"model.{k}" for k in self.model_inputs]
        self.dims.append("soil_class")
        for name, sc in c.soils.items():
            self.dims += [f"soils.{name}.{p}" for p in sc.sampled]
        self.dims.append("rock")
        # After "rock": a campaign without layers keeps its dimensions, and so its samples.
        self.dims += profile_dims(c)
        self.layered = is_layered(c)
        self.planar = bool(off_vertical_inputs(c))
        self.terrain_names = list(c.terrains)
        self.soil_names = list(c.soils)
        self.designs = c.designs
        effect_params = set(c.model.param_names)
        self.soil_params = sorted({p for sc in c.soils.values() for p in sc.sampled
                                   if p not in effect_params})
        self.effect_params = list(c.model.param_names)
        self.rock_fields = [RockField(t.rock_abundance, c.probe.diameter_m, c.rock_min_diameter_m)
                            for t in c.terrains.values()]
        self.sampler = UnitSampler(c.sampler, c.seed, len(self.dims), c.samples, c.n_cells,
                                   c.replicates)

    def dim(self, name: str) -> int:
        return self.dims.index(name)

    @property
    def input_variables(self) -> list[str]:
        """Sampled inputs as result variables, under their config names."""
        design = list(self.cfg.design)
        layer = sorted({f"soil.{p}" for sc in self.cfg.soils.values() for p in sc.layer_sampled})
        ice = (["ice_table_depth_m"] if any(t.ice_table_depth is not None
                                            for t in self.cfg.terrains.values()) else [])
        return (self.global_inputs + design + [f"soil.{p}" for p in self.soil_params]
                + self.effect_params + layer + ice)


@dataclass
class RowGroup:
    """Rows of a chunk that run on one kernel variant."""

    model: Model
    index: np.ndarray
    """Positions of the rows in the chunk."""
    rows: np.ndarray
    planar: np.ndarray | None = None
    """On an off-vertical campaign, the rows' planar parameter vectors
    (:func:`penrisk.planar.params_from_rows`), which run instead of ``rows``."""


@dataclass
class ChunkSample:
    """A chunk's samples: its kernel rows, one :class:`RowGroup` per kernel variant (one
    group on homogeneous ground), and what was sampled."""

    groups: list[RowGroup]
    sampled: dict[str, np.ndarray]
    """The sampled variables by name (result variables)."""
    big_rock: np.ndarray
    """Whether each sample's rock is at least the probe's diameter."""
    profiles: Profiles | None = None
    """Each sample's soil profile, on a layered campaign."""


def compute_chunk(cfg: CampaignConfig, i0: int, i1: int, parallel: bool = True,
                  plan: Plan | None = None, u: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Sample rows ``i0..i1-1``, run them, and judge each landing; arrays by variable name.

    ``u`` replaces the sampler's unit-cube rows (the sensitivity analysis brings its own).
    """
    return run_sample(cfg, sample_rows(cfg, i0, i1, plan, u), parallel)


def run_sample(cfg: CampaignConfig, sample: ChunkSample, parallel: bool = True
               ) -> dict[str, np.ndarray]:
    """Run a chunk's samples (:func:`sample_rows`) and judge each landing: the second half
    of :func:`compute_chunk`, which the serial runner calls while the next chunk is sampled."""
    groups, out = sample.groups, sample.sampled
    n = len(out["sample"])
    for group in groups:
        # Labels name the samples in a refused fixed step's message; under step control
        # nothing is refused, and 10^6 of them took 0.8 s to format.
        labels = (None if cfg.solver.adaptive
                  else [f"sample {i}" for i in out["sample"][group.index]])
        if group.planar is not None:
            from penrisk.planar import run_planar_rows
            res = run_planar_rows(group.planar, parallel=parallel, model=group.model)
        else:
            res, _ = run_rows(group.rows, model=group.model, t_max_s=cfg.solver.t_max_s,
                              parallel=parallel, labels=labels)
        for k in RESULT_VARIABLES + (PLANAR_RESULT_VARIABLES if group.planar is not None else ()):
            if len(groups) == 1:
                out[k] = res[k]
            else:
                out.setdefault(k, np.empty(n, dtype=res[k].dtype))[group.index] = res[k]
    if sample.profiles is not None:
        out["stop_layer"] = sample.profiles.stop_layer(out["depth_m"])
        if "ice_table_depth_m" in out:
            with np.errstate(invalid="ignore"):  # NaN: no ice table there
                out["stopped_on_ice"] = out["depth_m"] >= out["ice_table_depth_m"]
    _judge(cfg, out, sample.big_rock)
    return out


def _planar_params(cfg: CampaignConfig, plan: Plan, table, soil_cols, terrain, profiles):
    """``(rows, index, profile_layers, model) -> planar parameter vectors`` of those rows on an
    off-vertical campaign (:func:`penrisk.planar.params_from_rows`), else ``-> None``."""
    if not plan.planar:
        return lambda rows, index, layers, model: None
    from penrisk.planar import params_from_rows
    phi = soil_cols["phi_deg"]
    phi = np.where(np.isfinite(phi), phi, jaky_phi_deg(soil_cols["K0"]))
    if profiles is not None:  # below an ice table the base is the ice
        for t, terr in enumerate(cfg.terrains.values()):
            if terr.ice_table_depth is not None:
                phi = np.where(terrain == t, terr.ice_soil.friction_angle_deg, phi)
    angles = {k.split(".")[1]: table[_COLUMN[k]] for k in PLANAR_INPUTS}
    p = cfg.probe

    def of(rows, index, layers, model):
        return params_from_rows(rows, {k: np.asarray(v)[index] for k, v in angles.items()},
                                phi[index], cg_from_nose_m=p.cg_from_nose_m,
                                pitch_inertia_kgm2=p.pitch_inertia_kgm2,
                                payload_seat_from_nose_m=p.payload_seat_from_nose_m,
                                t_max_s=cfg.solver.t_max_s, profile_layers=layers,
                                model=model)
    return of


def sample_rows(cfg: CampaignConfig, i0: int, i1: int, plan: Plan | None = None,
                u: np.ndarray | None = None) -> ChunkSample:
    """Samples ``i0..i1-1`` as kernel rows, and what was sampled (what
    :func:`compute_chunk` runs)."""
    plan = plan or Plan(cfg)
    n = i1 - i0
    idx = np.arange(i0, i1, dtype=np.int64)
    u = plan.sampler.u(i0, i1) if u is None else u
    cell = idx % cfg.n_cells
    n_terr = len(plan.terrain_names)
    terrain = cell % n_terr
    design = cell // n_terr

    table: dict[str, np.ndarray] = {}
    out: dict[str, np.ndarray] = {"sample": idx, "terrain": terrain.astype(np.int16),
                                  "design": design.astype(np.int16),
                                  "replicate": plan.sampler.replicate(idx).astype(np.int16)}
    base = {**probe_columns(cfg.probe), "gravity_mps2": cfg.probe.gravity_mps2,
            "dt_s": cfg.solver.step_s, "depth_tol_m": cfg.solver.depth_tol,
            "peak_rel_tol": cfg.solver.peak_tol, "rock_bluntness": Impact.rock_bluntness,
            "v0_mps": np.nan}
    for k, v in base.items():
        table[k] = np.full(n, float(v))
    for k in PLANAR_INPUTS:
        table[_COLUMN[k]] = np.zeros(n)
    rock_density = np.full(n, Impact.rock_density_kgm3)
    # impact.* after probe.*: impact.gravity_mps2 overrides the probe's own gravity.
    for name, dist in sorted(cfg.inputs.items(), key=lambda kv: kv[0].startswith("impact.")):
        values = dist.params["value"] if dist.is_fixed else dist.ppf(u[:, plan.dim(name)])
        if name == "impact.rock_density_kgm3":
            rock_density[:] = values
        else:
            table[_COLUMN[name]][:] = values
        if not dist.is_fixed:
            out[name] = np.asarray(values, dtype=float)
    grid = cfg.designs
    for k in cfg.design:
        col = np.asarray([d[k] for d in grid], dtype=float)[design]
        if k == "impact.rock_density_kgm3":
            rock_density = col
        else:
            table[_COLUMN[k]] = col
        out[k] = col
    # The hard stop follows the limiter stiffness unless set (docs/model/baseline.md: 50 k_LL).
    table["k_stop_Npm"] = hard_stop_stiffness(table["k_ll_Npm"], table["k_stop_Npm"])

    # ---- soil class per row, then its parameters
    weights = np.array([[cfg.terrains[t].soil_weights.get(s, 0.0) for s in plan.soil_names]
                        for t in plan.terrain_names])
    cum = np.cumsum(weights, axis=1)
    cum[:, -1] = 1.0 + 1e-12  # round-off must not leave a row without a class
    u_class = u[:, plan.dim("soil_class")]
    soil_class = np.sum(u_class[:, None] >= cum[terrain], axis=1).astype(np.int16)
    out["soil_class"] = soil_class
    soil_cols = {k: np.empty(n) for k in ("rho_kgm3", "E_Pa", "nu", "mu", "K0", "Cd", "Cms", "phi_deg")}
    # Effect parameters: the model's value, or its [model] distribution, for every row;
    # a soil class's own value or prior then overrides it for that class's rows.
    model = cfg.model
    effect_cols = {k: np.full(n, v) for k, v in zip(model.param_names, model.theta)}
    for k, dist in cfg.model_dists.items():
        effect_cols[k] = dist.ppf(u[:, plan.dim(f"model.{k}")])
    for c, (sname, sc) in enumerate(cfg.soils.items()):
        rows = soil_class == c
        if not rows.any():
            continue
        b = sc.base
        vals = {"rho_kgm3": b.rho_kgm3, "E_Pa": b.E_Pa, "nu": b.nu, "mu": b.mu, "Cd": b.Cd,
                "Cms": b.Cms, "phi_deg": b.phi_deg if b.phi_deg is not None else np.nan,
                "K0": b.K0 if b.K0 is not None else np.nan}
        vals = {k: np.full(rows.sum(), float(v)) for k, v in vals.items()}
        for p, dist in (*sc.dists.items(), *sc.effect_dists.items()):
            vals[p] = (np.full(rows.sum(), dist.params["value"]) if dist.is_fixed
                       else dist.ppf(u[rows, plan.dim(f"soils.{sname}.{p}")]))
        if sc.prior_params:
            drawn = sc.prior_sample(np.stack([u[rows, plan.dim(f"soils.{sname}.{p}")]
                                              for p in sc.prior_params], axis=1))
            for j, p in enumerate(sc.prior_params):
                vals[p] = drawn[:, j]
        for p in effect_cols:
            if p in vals:
                effect_cols[p][rows] = vals[p]
        given_k0 = sc.base.K0 is not None or "K0" in sc.dists
        if not given_k0:
            vals["K0"] = jaky_k0(vals["phi_deg"])
        for k in soil_cols:
            soil_cols[k][rows] = vals[k]
    for p in plan.soil_params:
        out[f"soil.{p}"] = soil_cols[p].copy()
    profiles = None
    if plan.layered:
        phi = soil_cols["phi_deg"]
        # a class soil given by K0 alone: the angle Jaky's rule gives it (Soil.friction_angle_deg)
        phi = np.where(np.isfinite(phi), phi, jaky_phi_deg(soil_cols["K0"]))
        profiles = sample_profiles(cfg, plan, u, terrain, soil_class,
                                   {k: soil_cols[k] for k in ("rho_kgm3", "E_Pa", "nu", "mu",
                                                              "K0", "Cd", "Cms")}, phi, out)
        soil_cols = {**soil_cols, **profiles.base}
    for k in ("rho_kgm3", "E_Pa", "nu", "mu", "K0", "Cd", "Cms"):
        table[k] = soil_cols[k]

    # ---- rocks
    u_rock = u[:, plan.dim("rock")]
    rock_d = np.zeros(n)
    for t, field_ in enumerate(plan.rock_fields):
        rows = terrain == t
        rock_d[rows] = field_.sample_diameter(u_rock[rows])
    table["rock_diameter_m"] = rock_d
    table["rock_mass_kg"] = rock_density * math.pi * rock_d**3 / 6.0
    out["rock_diameter_m"] = rock_d
    out["rock_hit"] = rock_d > 0
    out["rock_abundance"] = np.array([cfg.terrains[t].rock_abundance for t in plan.terrain_names])[terrain]

    # ---- the kernel rows (compute_chunk runs each group once for the whole chunk)
    columns = {**{k: table[k] for k in INPUTS}, **effect_cols}
    planar_of = _planar_params(cfg, plan, table, soil_cols, terrain, profiles)
    if profiles is None:
        rows = _kernel_rows(cfg, columns, model)
        groups = [RowGroup(model, np.arange(n), rows,
                           planar_of(rows, np.arange(n), None, model))]
    else:
        groups = []
        for count in np.unique(profiles.n_layers):
            index = np.flatnonzero(profiles.n_layers == count)
            layers = None if count == HOMOGENEOUS else int(count)
            variant = model.with_profile(layers)
            cols = {k: v[index] for k, v in columns.items()}
            if count != HOMOGENEOUS:
                cols.update(profiles.columns(index, int(count)))
            rows = _kernel_rows(cfg, cols, variant)
            groups.append(RowGroup(variant, index, rows,
                                   planar_of(rows, index, layers, variant)))
    for k, col in effect_cols.items():
        out[k] = col
    return ChunkSample(groups, out, rock_d >= table["diameter_m"], profiles)


def _kernel_rows(cfg: CampaignConfig, columns: dict[str, np.ndarray], model: Model) -> np.ndarray:
    rows = rows_from_table(columns, model=model)
    if not cfg.solver.adaptive:
        # On a fixed step, a sampled soil can be stiff enough that the configured step
        # cannot be stable for that sample (the friction band, mostly): such a sample runs
        # at half its stability limit instead of stopping the campaign; the steps each
        # sample used are kept in the result.  The effects' own stiffness counts (cohesion
        # near its upper bound is a stiff damper), and on a profile every stratum's.
        # Under step control there is nothing to do: the control keeps each step stable
        # and accurate.
        limit = strata_stable_dt(rows, model, model.stability_terms(rows))
        rows[:, DT] = np.minimum(rows[:, DT], SAFETY * limit)
    return rows


def _judge(cfg: CampaignConfig, out: dict, big_rock: np.ndarray) -> None:
    s = cfg.success
    depth, g = out["depth_m"], out["payload_peak_g"]
    numerical = out["timed_out"] | out["diverged"]
    shallow = depth < s.depth_min_m
    deep = depth > s.depth_max_m
    over_g = g > s.payload_max_g
    bottomed = out["bottomed"] if s.no_bottoming else np.zeros_like(out["bottomed"])
    none = np.zeros(len(depth), dtype=bool)
    ricochet = out.get("ricochet", none)
    tilted = (np.abs(out["tilt_deg"]) > s.tilt_max_deg
              if s.tilt_max_deg is not None and "tilt_deg" in out else none)
    failed = numerical | shallow | deep | over_g | bottomed | ricochet | tilted
    on_ice = out.get("stopped_on_ice", np.zeros(len(depth), dtype=bool))
    mode = np.zeros(len(depth), dtype=np.int8)
    # Assign in reverse priority so the most fundamental cause is written last and wins.
    for code, cond in ((2, deep), (1, shallow), (8, tilted), (3, over_g), (4, bottomed),
                       (7, shallow & on_ice), (9, ricochet), (5, failed & big_rock),
                       (6, numerical)):
        mode[cond] = code
    out["success"] = ~failed
    out["failure_mode"] = mode


def variable_attrs(plan: Plan) -> dict[str, dict]:
    """CF attributes (units, long_name, flags) of every result variable, from the schema."""
    def flags(names, dtype):
        return {"flag_values": np.arange(len(names), dtype=dtype), "flag_meanings": " ".join(names)}

    names = ("sample", "design", "replicate", "rock_abundance", "rock_hit", "success",
             *RESULT_VARIABLES, *(("stop_layer", "stopped_on_ice") if plan.layered else ()),
             *(PLANAR_RESULT_VARIABLES if plan.planar else ()))
    attrs = {name: quantity_attrs(name) for name in names}
    attrs["terrain"] = {**quantity_attrs("terrain"), **flags(plan.terrain_names, np.int16)}
    attrs["soil_class"] = {**quantity_attrs("soil_class"), **flags(plan.soil_names, np.int16)}
    attrs["failure_mode"] = {**quantity_attrs("failure_mode"), **flags(FAILURE_MODES, np.int8)}
    attrs["rock_diameter_m"] = quantity_attrs(
        "rock_diameter_m", "diameter of the largest rock met by the nose (0: none)")
    for name in ("terrain", "soil_class", "failure_mode"):
        attrs[name].pop("units", None)  # CF: a flag variable has no units
    effect_params = set(plan.effect_params)
    for name in plan.input_variables:
        if name in effect_params:
            # An effect declares no units for its parameters: none is written rather
            # than a guessed one.
            attrs[name] = {"long_name": f"effect parameter {name} (of the model "
                                        f"{plan.cfg.model.name})"}
            continue
        field_ = name.split(".")[-1]
        attrs[name] = {"units": SCHEMA[field_].units if field_ in SCHEMA else "1",
                       "long_name": f"sampled input {name}"}
        if name.startswith("soil.layer") and field_ in SCHEMA:
            k = name[len("soil.layer"):].split(".")[0]
            attrs[name]["long_name"] = (f"{SCHEMA[field_].long_name.replace('a soil layer', 'a layer')}"
                                        f" (layer {k} from the surface, sampled)")
            attrs[name]["comment"] = ("NaN where the sample's soil class has no such layer; "
                                      "as sampled, before an ice table cuts it")
        if name == "ice_table_depth_m":
            attrs[name] = quantity_attrs(name)
    return attrs
