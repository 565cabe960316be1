"""Effects off vertical: the planar model reads the effect hooks at the nose face
(docs/model/planar.md, "Effects off vertical").

Checked against what does not come from the planar code: the lane kernel (a second
implementation of the same hooks) at zero angles, the force law of a hidden effect
written here, the work-energy balance and mirror symmetry.  Two model variants compile
here (tens of seconds each from a cold cache): the library's effects on all four hooks at
once, and the hidden crust of the drop-test tests (whose kernel variant they compile).
"""

import dataclasses as dc
import math

import numpy as np
import pytest
from hidden_forces import CRUST

import penrisk
from penrisk.campaign.config import load_campaign
from penrisk.effects import Model
from penrisk.effects.user import load_effects_file
from penrisk.planar import PlanarError, planar_params, simulate_planar
from penrisk.presets import MARS_DEM, MML

# bearing (rate-dependent: read at the axial speed), bearing and drag (the nose's shape),
# the soil swept up at impact, and an extra force: every hook, in one variant
ALL_HOOKS = ["rate_strength", "nose_ogive", "added_mass", "cohesion"]


def _impact(v0=50.0, dt=1e-5, **angles):
    solver = penrisk.Solver(dt_s=dt) if dt else penrisk.Solver()
    return penrisk.Impact(MML, MARS_DEM, v0, solver=solver, **angles)


@pytest.fixture(scope="module")
def crust_model(tmp_path_factory):
    f = tmp_path_factory.mktemp("effects") / "crust.py"
    f.write_text(CRUST)
    effect = load_effects_file(f)[0]
    return Model([effect], {"crust.F0": 4000.0, "crust.h": 0.06})


def test_every_hook_at_zero_angles_is_the_kernels():
    """The planar model with effects on all four hooks, vertical, against the kernel with
    the same effects, on the same fixed step (as the baseline's own vertical limit in
    tests/test_planar.py): the effects change the depth by a tenth, the two codes agree
    to rounding."""
    model = Model(ALL_HOOKS)
    impact = _impact()
    kernel = penrisk.simulate(impact, model=model, trace=False)
    flat = simulate_planar(impact, model=model, trace=False)
    baseline = penrisk.simulate(impact, trace=False)
    assert abs(kernel.depth_m - baseline.depth_m) > 0.05  # the effects matter here
    assert flat.depth_m == pytest.approx(kernel.depth_m, rel=1e-10)
    assert flat.payload_peak_g == pytest.approx(kernel.payload_peak_g, rel=1e-9)
    assert flat.nose_peak_g == pytest.approx(kernel.nose_peak_g, rel=1e-9)
    assert flat.t_stop_s == pytest.approx(kernel.t_stop_s, rel=1e-9)
    assert flat.tilt_deg == 0.0 and flat.lateral_m == 0.0


def test_on_layered_ground_too():
    """A crust over the Mars soil with the same effects: the planar model at zero angles
    against the layered kernel with them (one variant each), and off vertical the work
    balances."""
    from penrisk.parameters import Layer
    crust = dc.replace(MARS_DEM, name="crust", Cms=300.0, rho_kgm3=1700.0)
    layered = dc.replace(_impact(), layers=(Layer(0.1, crust),))
    model = Model(ALL_HOOKS)
    kernel = penrisk.simulate(layered, model=model, trace=False)
    flat = simulate_planar(layered, model=model, trace=False)
    assert abs(kernel.depth_m - penrisk.simulate(layered, trace=False).depth_m) > 0.05
    assert flat.depth_m == pytest.approx(kernel.depth_m, rel=1e-10)
    assert flat.nose_peak_g == pytest.approx(kernel.nose_peak_g, rel=1e-9)
    oblique = simulate_planar(dc.replace(layered, path_angle_deg=8.0, attack_deg=3.0),
                              model=model, trace=False)
    assert abs(oblique.energy_residual) < 1e-6


def test_as_the_angle_tends_to_zero_the_depth_tends_to_the_kernels():
    """Continuous, as the baseline's: the gap shrinks in proportion to the angle (the
    friction of the side's normal load is first order in it), 18 um at 1e-3 degrees."""
    model = Model(ALL_HOOKS)
    vertical = penrisk.simulate(_impact(), model=model, trace=False).depth_m
    gaps = [abs(simulate_planar(_impact(attack_deg=a), model=model, trace=False).depth_m
                - vertical) for a in (1e-1, 1e-2, 1e-3)]
    assert gaps[-1] < 3e-5
    for k in range(2):
        assert gaps[k] / gaps[k + 1] == pytest.approx(10.0, rel=0.2)


def test_the_extra_force_acts_along_the_axis_at_the_nose(crust_model):
    """The soil load with the hidden crust, against the baseline's at the same state: it
    differs by the crust's force (its law written in hidden_forces.py, evaluated here) at
    the nose tip's depth, while the face advances, along -e (through the centre of mass:
    no moment); and by nothing while the face backs off."""
    impact = _impact(path_angle_deg=12.0, attack_deg=4.0)
    p_crust = planar_params(impact, crust_model)
    p_base = planar_params(impact)
    th = math.radians(20.0)
    st, ct = math.sin(th), math.cos(th)
    from penrisk.core import planar as core
    a = p_base[core.P_A_CG]
    z_tip = 0.04
    x_c, z_c = -a * st, z_tip - a * ct
    # the face's axial speed u decides, not the vertical speed: advancing while the
    # centre of mass rises (u > 0 > vz), and backing off while it sinks (vz > 0 > u)
    for vx, vz, om, advancing in ((8.0, 30.0, 1.5, True), (8.0, -1.0, 0.0, True),
                                  (-8.0, 1.0, 0.0, False)):
        adv = z_tip / ct
        args = (x_c, z_c, vx, vz, th, om, adv, adv if advancing else adv + 0.01, 0.0)
        with_crust = crust_model.planar.soil_load(p_crust, *args)
        without = penrisk.BASELINE.planar.soil_load(p_base, *args)
        u = (vx + a * om * ct) * st + (vz - a * om * st) * ct
        force = 4000.0 * math.exp(-z_tip / 0.06) if u > 0.0 else 0.0
        assert (force > 0.0) == advancing
        if om == 0.0:  # the states where the two speeds differ in sign
            assert (u > 0.0) != (vz > 0.0)
        fx, fz, m = (w - b for w, b in zip(with_crust[:3], without[:3]))
        assert fx == pytest.approx(-force * st, rel=1e-9, abs=1e-9)
        assert fz == pytest.approx(-force * ct, rel=1e-9, abs=1e-9)
        assert m == pytest.approx(0.0, abs=1e-9)


def test_the_extra_force_reads_the_envelope_depth_and_the_axial_speed_off_vertical():
    """The hook's three arguments away from vertical, against the geometry written here:
    ``z`` the tip's depth, ``v`` the face's axial speed (its size, not only its sign) and
    ``z_max`` the depth of the face's deepest advance, which lies ``back`` further along the
    axis when the face has backed off (at zero angles the kernel comparisons pin them)."""
    from history_force import HISTORY_FORCE
    model = Model([HISTORY_FORCE], {"history_force.k": 1000.0})
    impact = _impact(path_angle_deg=12.0, attack_deg=4.0)
    p_eff = planar_params(impact, model)
    p_base = planar_params(impact)
    from penrisk.core import planar as core
    a = p_base[core.P_A_CG]
    th = math.radians(20.0)
    st, ct = math.sin(th), math.cos(th)
    z_tip = 0.05
    x_c, z_c = -a * st, z_tip - a * ct
    adv = z_tip / ct
    f_env = 0.5 * p_base[core.P_CMS] * 1e3  # any envelope force: both models read the same
    for vx, vz, om, back in ((8.0, 30.0, 1.5, 0.0), (8.0, 30.0, 1.5, 0.02),
                             (3.0, 12.0, -2.0, 0.05), (-2.0, 4.0, 0.5, 0.01)):
        args = (x_c, z_c, vx, vz, th, om, adv, adv + back, f_env)
        fx, fz, m = (w - b for w, b in zip(model.planar.soil_load(p_eff, *args)[:3],
                                           penrisk.BASELINE.planar.soil_load(p_base, *args)[:3]))
        u = (vx + a * om * ct) * st + (vz - a * om * st) * ct
        z_env = z_tip + back * ct  # the deepest point of the face, back along the axis
        force = 1000.0 * (z_tip + 3.0 * z_env) * u
        assert abs(force) > 10.0
        assert fx == pytest.approx(-force * st, rel=1e-9, abs=1e-9)
        assert fz == pytest.approx(-force * ct, rel=1e-9, abs=1e-9)
        assert m == pytest.approx(0.0, abs=1e-9)


def test_off_vertical_with_effects_the_work_balances_and_mirrors(crust_model):
    for model in (Model(ALL_HOOKS), crust_model):
        angles = dict(path_angle_deg=8.0, attack_deg=4.0, pitch_rate_dps=10.0)
        r = simulate_planar(_impact(**angles), model=model, trace=False)
        mirrored = simulate_planar(_impact(**{k: -v for k, v in angles.items()}),
                                   model=model, trace=False)
        base = simulate_planar(_impact(**angles), trace=False)
        assert abs(r.energy_residual) < 1e-6
        assert abs(r.depth_m - base.depth_m) > 1e-3  # the effect acted
        assert mirrored.depth_m == pytest.approx(r.depth_m, rel=1e-12)
        assert mirrored.tilt_deg == pytest.approx(-r.tilt_deg, rel=1e-10)
        assert mirrored.lateral_m == pytest.approx(-r.lateral_m, rel=1e-10)


def test_added_mass_off_vertical_keeps_the_axial_momentum(crust_model):
    """The soil swept up at impact, struck along the axis (no friction): the primary's
    axial momentum is shared with it, its speed across the axis is kept, and it joins at
    the nose tip (the primary's mass and centre of mass move, the system's centre of mass
    and inertia about the tip are kept)."""
    from penrisk.core import planar as core
    model = Model(["added_mass"])
    impact = _impact(path_angle_deg=10.0, attack_deg=6.0)
    p0, p1 = planar_params(impact), planar_params(impact, model)
    m_soil = p1[core.P_M1] - p0[core.P_M1]
    assert m_soil > 0.0
    # the payload on its limiter is not struck: the primary alone shares its speed
    u0 = 50.0 * math.cos(math.radians(6.0))
    assert u0 - p1[core.P_DU0] == pytest.approx(u0 * p0[core.P_M1] / (p0[core.P_M1] + m_soil),
                                                rel=1e-12)
    # without added mass (an effect on another hook) the numbers are the baseline's
    p2 = planar_params(impact, crust_model)
    np.testing.assert_array_equal(p2[:core.ROW_AT], p0)
    # the soil at the tip: the primary's centre of mass moves forward by m_soil / m1 of it
    assert p1[core.P_A_CG] * p1[core.P_M1] == pytest.approx(p0[core.P_A_CG] * p0[core.P_M1],
                                                            rel=1e-12)
    inertia_tip = p0[core.P_I1] + p0[core.P_M1] * p0[core.P_A_CG] ** 2
    assert p1[core.P_I1] + p1[core.P_M1] * p1[core.P_A_CG] ** 2 == pytest.approx(
        inertia_tip, rel=1e-12)


def test_an_effect_that_stands_for_the_rotation_is_refused_off_vertical():
    # (a campaign's refusal: tests/test_planar.py, with the other refused configs)
    with pytest.raises(PlanarError, match="count that loss twice"):
        simulate_planar(_impact(attack_deg=2.0), model=Model(["tilt_loss", "cohesion"]))


def test_an_off_vertical_campaign_runs_its_effects(tmp_path):
    """Each sample of an off-vertical campaign with effects is the impact simulate gives
    with them (the campaign's own effect values)."""
    import xarray as xr

    from penrisk.campaign import run_campaign
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        '[campaign]\nname = "t"\nsamples = 6\nseed = 3\n[probe]\npreset = "mml"\n'
        '[impact]\nv0_mps = {dist = "uniform", low = 40.0, high = 60.0}\n'
        'attack_deg = {dist = "uniform", low = -5.0, high = 5.0}\n'
        '[solver]\ndepth_tol_m = 1e-4\npeak_rel_tol = 0.01\n'
        f'[model]\neffects = {ALL_HOOKS!r}\n'.replace("'", '"')
        + '[success]\ndepth_min_m = 0.3\ndepth_max_m = 0.8\npayload_max_g = 300.0\n'
        '[soils.s]\npreset = "mars-dem"\n[terrains.t]\nsoils = {s = 1.0}\n')
    config = load_campaign(cfg)
    out = tmp_path / "r.nc"
    run_campaign(config, out, progress=False)
    with xr.open_dataset(out) as ds:
        depth = ds["depth_m"].values
        v0 = ds["impact.v0_mps"].values
        attack = ds["impact.attack_deg"].values
    solver = penrisk.Solver(depth_tol_m=1e-4, peak_rel_tol=0.01)
    for k in (0, 3):
        imp = dc.replace(_impact(float(v0[k]), attack_deg=float(attack[k])), solver=solver)
        r = simulate_planar(imp, model=config.model, trace=False)
        assert r.depth_m == pytest.approx(depth[k], rel=1e-9)
        plain = simulate_planar(imp, trace=False)
        assert abs(plain.depth_m - depth[k]) > 1e-3
    assert np.isfinite(depth).all()


def test_the_initial_angle_is_fitted_on_the_model_with_its_effects():
    """The lab tests' depths made at 3 degrees on a model with effects give back 3
    degrees when the fit takes that model; its vertical comparison is that model's too."""
    from test_planar import STONE_FREE, lab_depths_made_at

    from penrisk.calibration.attitude import fit_attack_angle
    model = Model(ALL_HOOKS)
    tests = STONE_FREE
    _, made, ids, impacts = lab_depths_made_at(3.0, model)
    fit = fit_attack_angle(made, tests=tests, model=model, bounds_deg=(1.5, 4.5))
    assert fit.attack_deg == pytest.approx(3.0, abs=0.05)
    assert fit.rmse_m < 2e-4 < fit.rmse_vertical_m
    vertical = [penrisk.simulate(impacts[ids.index(t)], model=model, trace=False).depth_m
                for t in tests]
    np.testing.assert_allclose(fit.depth_vertical_m, vertical, rtol=1e-12)
    # the fit ran the model: the baseline at the same angle misses these depths by far more
    baseline = [simulate_planar(dc.replace(impacts[ids.index(t)], attack_deg=3.0),
                                trace=False).depth_m for t in tests]
    assert np.sqrt(np.mean((np.array(baseline) - fit.measured_depth_m) ** 2)) > 10 * fit.rmse_m
