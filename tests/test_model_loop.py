"""One model from the drop tests to the landing risk: a model is named the same way in every
command (``--effect``, ``--effect-file``, ``--model``, ``--set EFFECT.PARAM=VALUE``),
calibration exports it whole, and campaigns run it with its calibrated uncertainty.

The hidden force is written here, in the test, as a user effect file; each step is checked
against another implementation: a campaign's depths against ``simulate`` with the same
values, ``compare --model`` against the calibration's own RMSE, a model file against the
calibration result it was written from.
"""

import hashlib
import json
import textwrap

import numpy as np
import pytest
import xarray as xr

import penrisk
import penrisk.cli
from conftest import FULL
from hidden_forces import CRUST
from penrisk.calibration import synthetic_campaign
from penrisk.effects.registry import EffectError, Model
from penrisk.effects.user import load_effects_file
from penrisk.model import ModelFileError, read_model_file, resolve_model
from penrisk.presets import MML, MARS_DEM

N_TESTS = 12 if FULL else 8

# The force the data hide: hidden_forces.CRUST, a hard surface layer whose resistance
# decays with depth (the text tests/test_forward.py uses too: its kernel variants compile
# once for both).
TRUE = {"crust.F0": 4000.0, "crust.h": 0.06}


def _main(args):
    return penrisk.cli.main([str(a) for a in args])


# --------------------------------------------------------------------------- the model

def test_model_values_are_checked_by_name_and_bounds():
    m = Model(["depth_hardening"])
    assert m.theta == [1.0]  # the declared initial value
    assert Model(["depth_hardening"], {"depth_hardening.h": 0.3}).theta == [0.3]
    with pytest.raises(EffectError, match=r"did you mean 'depth_hardening.h'"):
        Model(["depth_hardening"], {"depth_hardening.hh": 0.3})
    with pytest.raises(EffectError, match=r"outside its declared bounds \[0.02, 50\]"):
        Model(["depth_hardening"], {"depth_hardening.h": 100.0})
    with pytest.raises(EffectError, match="not switched on: switch it on first"):
        Model([], {"depth_hardening.h": 0.3})
    with pytest.raises(EffectError, match="did you mean 'cohesion'"):
        Model([], {"cohesio.c": 3.0})
    with pytest.raises(EffectError, match="not a number"):
        Model(["cohesion"], {"cohesion.c": "soft"})
    # the values never enter the compiled kernel's key: one kernel for every value
    assert Model(["cohesion"], {"cohesion.c": 5.0})._key() == Model(["cohesion"])._key()


def test_set_reaches_simulate_as_the_python_api_gives_it(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert _main(["simulate", "--probe", "mml", "--soil", "mars-dem", "--v0", 50, "--effect",
                  "depth_hardening", "--set", "depth_hardening.h=0.4", "--json", out]) == 0
    assert "depth_hardening.h = 0.4" in capsys.readouterr().out
    got = json.loads(out.read_text())
    ref = penrisk.simulate(penrisk.Impact(MML, MARS_DEM, 50.0),
                           model=Model(["depth_hardening"]), theta=[0.4], trace=False)
    assert got["depth_m"] == ref.depth_m
    base = penrisk.simulate(penrisk.Impact(MML, MARS_DEM, 50.0), trace=False)
    assert ref.depth_m < base.depth_m  # hardening: shallower
    # a parameter of an effect that is not on, and a value out of bounds: exit 2
    assert _main(["simulate", "--v0", 9.6, "--set", "depth_hardening.h=0.4"]) == 2
    assert "not switched on" in capsys.readouterr().err
    assert _main(["simulate", "--v0", 9.6, "--effect", "depth_hardening",
                  "--set", "depth_hardening.h=99"]) == 2
    assert "bounds [0.02, 50]" in capsys.readouterr().err


# --------------------------------------------------------------------------- calibrated

@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    """Drop tests with the crust hidden in them, calibrated with the crust switched on
    through the CLI, exported as a model and as a prior."""
    tmp = tmp_path_factory.mktemp("loop")
    effect_file = tmp / "crust.py"
    effect_file.write_text(CRUST)
    effect = load_effects_file(effect_file)[0]
    camp = synthetic_campaign(tmp / "drops", effect=effect, theta=[TRUE["crust.F0"],
                              TRUE["crust.h"]], n_tests=N_TESTS, series=3, seed=21)
    files = {"model": tmp / "model.toml", "prior": tmp / "wf34.toml", "json": tmp / "cal.json"}
    rc = _main(["calibrate", camp.path, "--effect-file", effect_file, "--cv", "none",
                "--json", files["json"], "--export-model", files["model"],
                "--export-prior", files["prior"], "--prior-soil", "wf34"])
    assert rc == 0
    return tmp, camp, effect_file, files, json.loads(files["json"].read_text())


def test_exported_model_is_the_calibration(calibrated):
    tmp, camp, effect_file, files, cal = calibrated
    mf = read_model_file(files["model"])
    assert [e.name for e in mf.model.effects] == ["crust"]
    for name in ("crust.F0", "crust.h"):
        assert mf.model.values[name] == pytest.approx(cal["params"][name]["value"], rel=1e-12)
        # the hidden force comes back (within three standard errors)
        assert abs(cal["params"][name]["value"] - TRUE[name]) < 3 * cal["params"][name]["stderr"]
    for soil in ("wf34", "syar"):
        assert mf.soils[soil]["Cms"] == pytest.approx(cal["params"][f"{soil}.Cms"]["value"])
    cov = mf.covariance
    assert cov["params"] == cal["param_order"]
    np.testing.assert_allclose(cov["matrix"], cal["cov_fitted"]["matrix"], rtol=1e-12)
    assert cov["space"] == cal["cov_fitted"]["space"]
    assert mf.source["score"] == pytest.approx(cal["score"])
    assert "score_cv" not in mf.source or mf.source["score_cv"] is None  # --cv none: unknown
    text = files["model"].read_text()
    assert f'sha256 = "{hashlib.sha256(effect_file.read_bytes()).hexdigest()}"' in text
    assert 'path = "crust.py"' in text  # relative: the model moves with its effect file


def test_compare_with_the_model_reproduces_the_fitted_error(calibrated, capsys):
    tmp, camp, _, files, cal = calibrated
    out = tmp / "cmp.json"
    assert _main(["compare", camp.path, "--model", files["model"], "--dt", 5e-5,
                  "--json", out]) == 0
    assert "soils with Cd, Cms from" in capsys.readouterr().out
    got = json.loads(out.read_text())
    for q in ("depth_m", "payload_peak_g", "nose_peak_g"):
        assert got["rmse"][q] == pytest.approx(cal["rmse"][q], rel=5e-3), q
    # and the baseline misses by far more
    base = tmp / "base.json"
    assert _main(["compare", camp.path, "--dt", 5e-5, "--json", base]) == 0
    assert json.loads(base.read_text())["rmse"]["depth_m"] > 3 * got["rmse"]["depth_m"]


def test_a_model_file_is_refused_when_it_is_not_what_was_exported(calibrated, tmp_path, capsys):
    _, camp, effect_file, files, _ = calibrated
    moved = tmp_path / "model.toml"
    text = files["model"].read_text()
    moved.write_text(text)
    with pytest.raises(ModelFileError, match="does not exist"):
        read_model_file(moved)  # its effect file stayed behind
    (tmp_path / "crust.py").write_text(CRUST + "\n# edited\n")
    assert _main(["compare", camp.path, "--model", moved]) == 2
    assert "has changed since the model was written" in capsys.readouterr().err
    (tmp_path / "crust.py").write_text(CRUST)
    assert read_model_file(moved).model.values  # restored: it reads again
    for old, new, message in (
            ("format_version = 1", "format_version = 2", "format_version 2"),
            ('version = "0.1.0"', 'version = "9.0.0"', "newer than this penrisk"),
            ('format = "penrisk-model"', 'format = "other"', "not a penrisk model file")):
        moved.write_text(text.replace(old, new))
        with pytest.raises(ModelFileError, match=message):
            read_model_file(moved)
    moved.write_text(text.replace("[values]", "[values]\n\"crust.Fx\" = 1.0"))
    with pytest.raises(ModelFileError, match="did you mean 'crust.F0'"):
        read_model_file(moved)


def test_calibrate_starts_from_the_model_and_diagnose_cli_takes_it(calibrated):
    tmp, camp, _, files, cal = calibrated
    model, mf = resolve_model(model_file=files["model"])
    assert model.param_names == ["crust.F0", "crust.h"]
    # --effect on top of a model file adds to it; the file's values are kept
    model2, _ = resolve_model(["depth_hardening"], model_file=files["model"],
                              values={"depth_hardening.h": 0.7})
    assert model2.param_names == ["crust.F0", "crust.h", "depth_hardening.h"]
    assert model2.theta[:2] == model.theta and model2.theta[2] == 0.7


# --------------------------------------------------------------------------- campaigns

CAMPAIGN = """\
[campaign]
samples = {samples}
seed = 3
chunk_size = {chunk}
[probe]
preset = "mml"
[impact]
v0_mps = {{dist = "uniform", low = 40.0, high = 60.0}}
[solver]
dt_s = 2e-5
[success]
depth_min_m = 0.3
depth_max_m = 0.85
payload_max_g = 300.0
{soils}
[terrains.plain]
soils = {{{mix}}}
{model}
"""


def _campaign(tmp_path, soils, mix, model="", samples=300, chunk=100, name="c"):
    path = tmp_path / f"{name}.toml"
    path.write_text(CAMPAIGN.format(samples=samples, chunk=chunk, soils=soils, mix=mix,
                                    model=model))
    return path


def _dataset(path):
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def _campaign_solver(ds, i):
    """The solver a campaign result says sample ``i`` ran: its tolerances, or on a fixed
    step the step it took (half the stability limit where the configured one was not
    stable)."""
    if ds.attrs["solver_dt_s"] > 0:
        assert ds["dt_min_s"].values[i] == ds["dt_max_s"].values[i]
        return penrisk.Solver(dt_s=float(ds["dt_min_s"].values[i]))
    return penrisk.Solver(depth_tol_m=float(ds.attrs["solver_depth_tol_m"]),
                          peak_rel_tol=float(ds.attrs["solver_peak_rel_tol"]))


def _simulate_rows(ds, model, rows):
    """Each row again through penrisk.simulate: the same impact, built another way."""
    import dataclasses
    depths = []
    for i in rows:
        soil = dataclasses.replace(MARS_DEM, Cms=float(ds["soil.Cms"].values[i])
                                   if "soil.Cms" in ds else MARS_DEM.Cms)
        values = {k: float(ds[k].values[i]) for k in model.param_names}
        imp = penrisk.Impact(MML, soil, float(ds["impact.v0_mps"].values[i]),
                             solver=_campaign_solver(ds, i))
        depths.append(penrisk.simulate(imp, model=model.with_values(values), trace=False).depth_m)
    return np.array(depths)


def test_campaign_runs_its_model_as_simulate_does(tmp_path, capsys):
    (tmp_path / "crust.py").write_text(CRUST)
    soils = """\
[soils.loose]
preset = "mars-dem"
"crust.h" = {dist = "uniform", low = 0.02, high = 0.1}
[soils.firm]
preset = "mars-dem"
"crust.h" = 0.03
"""
    model = """\
[model]
effects = ["depth_hardening"]
effect_files = ["crust.py"]
"crust.F0" = {dist = "uniform", low = 1000.0, high = 8000.0}
"depth_hardening.h" = 2.0
"""
    cfg = _campaign(tmp_path, soils, "loose = 0.5, firm = 0.5", model)
    out = tmp_path / "r.nc"
    assert _main(["run", cfg, "-o", out, "--quiet"]) == 0
    assert "model depth_hardening+crust" in capsys.readouterr().out
    ds = _dataset(out)
    loose = ds["soil_class"].values == 0
    for name in ("crust.F0", "crust.h", "depth_hardening.h"):
        assert name in ds and "effect parameter" in ds[name].attrs["long_name"]
    assert np.all(ds["depth_hardening.h"].values == 2.0)
    assert np.all(ds["crust.h"].values[~loose] == 0.03)
    h = ds["crust.h"].values[loose]
    assert 0.02 <= h.min() and h.max() <= 0.1 and h.std() > 0.01
    f0 = ds["crust.F0"].values
    assert 1000 <= f0.min() and f0.max() <= 8000
    desc = json.loads(ds.attrs["model_description"])
    assert desc["effects"] == ["depth_hardening", "crust"]
    assert desc["effect_files"][0]["sha256"] == hashlib.sha256(CRUST.encode()).hexdigest()
    m = Model(["depth_hardening", load_effects_file(tmp_path / "crust.py")[0]])
    rows = [0, 1, 2, 3, 7, 11]
    np.testing.assert_array_equal(ds["depth_m"].values[rows], _simulate_rows(ds, m, rows))
    # --set on the command line replaces the [model] value (and the distribution)
    out2 = tmp_path / "r2.nc"
    assert _main(["run", cfg, "-o", out2, "--quiet", "--set", "crust.F0=2500"]) == 0
    assert np.all(_dataset(out2)["crust.F0"].values == 2500.0)


def test_campaign_samples_a_calibrated_prior_with_its_effects(calibrated, tmp_path):
    tmp, _, _, files, cal = calibrated
    cfg = _campaign(tmp, f'[soils.lab]\nprior = "{files["prior"].name}"\n', "lab = 1.0",
                    samples=400, chunk=200, name="prior_campaign")
    from penrisk.campaign import load_campaign
    c = load_campaign(cfg)
    assert [e.name for e in c.model.effects] == ["crust"]  # the prior switched it on
    sc = c.soils["lab"]
    assert sc.prior_params == ("Cd", "Cms", "crust.F0", "crust.h")
    # the sampler: correlated as fitted (Birge-inflated), never outside the bounds
    rng = np.random.default_rng(0)
    n = 40000 if FULL else 20000
    draws = sc.prior_sample(rng.random((n, 4)))
    lower = np.array([b[0] for b in sc.prior_bounds])
    upper = np.array([b[1] for b in sc.prior_bounds])
    assert np.all(draws >= lower) and np.all(draws <= upper)
    idx = [cal["param_order"].index(p) for p in ("wf34.Cd", "wf34.Cms", "crust.F0", "crust.h")]
    want = np.asarray(cal["cov_fitted"]["matrix"])[np.ix_(idx, idx)] * cal["birge_ratio"] ** 2
    x = np.column_stack([np.log(draws[:, j]) if sp == "log" else
                         (draws[:, j] - lower[j]) / (upper[j] - lower[j])
                         for j, sp in enumerate(sc.prior_space)])
    sd = np.sqrt(np.diag(want))
    got = np.cov(x.T)
    # far from the bounds (here: every parameter) truncation changes nothing measurable
    np.testing.assert_allclose(np.sqrt(np.diag(got)), sd, rtol=0.05)
    corr = got / np.outer(np.sqrt(np.diag(got)), np.sqrt(np.diag(got)))
    np.testing.assert_allclose(corr, want / np.outer(sd, sd), atol=0.05)
    # a run: the drawn values are result variables and the depths are simulate's
    out = tmp / "prior.nc"
    assert _main(["run", cfg, "-o", out, "--quiet"]) == 0
    ds = _dataset(out)
    assert {"soil.Cd", "soil.Cms", "crust.F0", "crust.h"} <= set(ds.data_vars)
    assert ds["crust.F0"].std() > 0
    rows = [0, 5, 9]
    m = Model([load_effects_file(tmp / "crust.py")[0]])
    import dataclasses
    depths = []
    for i in rows:
        soil = dataclasses.replace(c.soils["lab"].base, Cd=float(ds["soil.Cd"].values[i]),
                                   Cms=float(ds["soil.Cms"].values[i]))
        imp = penrisk.Impact(MML, soil, float(ds["impact.v0_mps"].values[i]),
                             solver=_campaign_solver(ds, i))
        depths.append(penrisk.simulate(imp, model=m, theta=[float(ds["crust.F0"].values[i]),
                                                            float(ds["crust.h"].values[i])],
                                       trace=False).depth_m)
    np.testing.assert_array_equal(ds["depth_m"].values[rows], depths)


def test_resume_refuses_an_edited_effect_file(tmp_path):
    from penrisk.campaign import ResumeError, load_campaign, run_campaign
    from penrisk.campaign.runner import _write_manifest, partial_dir
    effect = tmp_path / "crust.py"
    effect.write_text(CRUST)
    cfg_path = _campaign(tmp_path, '[soils.s]\npreset = "mars-dem"\n', "s = 1.0",
                         '[model]\neffect_files = ["crust.py"]\n')
    out = tmp_path / "r.nc"
    part = partial_dir(out)
    part.mkdir()
    _write_manifest(part, load_campaign(cfg_path))
    effect.write_text(CRUST.replace("2e4", "3e4"))
    with pytest.raises(ResumeError, match=r"crust.py \(edited\) changed"):
        run_campaign(load_campaign(cfg_path), out, resume=True, progress=False)


@pytest.mark.parametrize("model, soils, message", [
    ('[model]\neffects = ["depth_hardening"]\n"depth_hardening.h" = {dist = "uniform", '
     'low = 0.0, high = 1.0}\n', "", "outside the declared bounds [0.02, 50]"),
    ('[model]\n"depth_hardening.h" = 0.5\n', "", "not switched on"),
    ('[model]\neffects = ["depth_hardening"]\n"depth_hardening.hx" = 0.5\n', "",
     "did you mean 'depth_hardening.h'"),
    ('[model]\neffects = ["depth_hardening"]\n', '"depth_hardening.h" = 80.0\n',
     "outside its declared bounds"),
    ('[model]\neffect = ["depth_hardening"]\n', "", "did you mean 'effects'"),
    ('[model]\nfile = "missing.toml"\n', "", "missing.toml does not exist"),
    ('[model]\neffect_files = ["unbounded.py"]\n"open.k" = {dist = "uniform", low = 1.0, '
     'high = 2.0}\n', "", "declares no finite bounds"),
])
def test_bad_model_tables_are_refused_before_anything_is_written(tmp_path, capsys, model,
                                                                 soils, message):
    (tmp_path / "unbounded.py").write_text(textwrap.dedent('''\
        import penrisk

        @penrisk.effect(name="open", params={"k": (1.0, 0.0, float("inf"))})
        def open_force(z, v, theta):
            return theta[0] * z
        '''))
    cfg = _campaign(tmp_path, f'[soils.s]\npreset = "mars-dem"\n{soils}', "s = 1.0", model)
    out = tmp_path / "r.nc"
    assert _main(["run", cfg, "-o", out, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err and str(cfg) in err
    assert not out.exists() and not (tmp_path / "r.nc.partial").exists()


def test_dask_workers_run_a_user_effect_as_this_process_does(tmp_path):
    pytest.importorskip("distributed")
    from penrisk.campaign import load_campaign, run_campaign
    (tmp_path / "crust.py").write_text(CRUST)
    cfg = load_campaign(_campaign(
        tmp_path, '[soils.s]\npreset = "mars-dem"\n', "s = 1.0",
        '[model]\neffect_files = ["crust.py"]\n"crust.F0" = {dist = "uniform", low = 1e3, '
        'high = 5e3}\n', samples=200, chunk=100))
    here, there = tmp_path / "here.nc", tmp_path / "there.nc"
    run_campaign(cfg, here, progress=False)
    run_campaign(cfg, there, dask="local:1", progress=False)
    a, b = _dataset(here), _dataset(there)
    for k in a.data_vars:
        np.testing.assert_array_equal(a[k].values, b[k].values, err_msg=k)


def test_run_with_a_model_file_samples_its_calibrated_soil(calibrated, tmp_path, capsys):
    tmp, _, _, files, cal = calibrated
    cfg = _campaign(tmp_path, '[soils.lab]\ncalibrated = "wf34"\n', "lab = 1.0", samples=200)
    assert _main(["run", cfg, "-o", tmp_path / "none.nc", "--quiet"]) == 2
    assert "needs a model file" in capsys.readouterr().err
    out = tmp_path / "fit.nc"
    assert _main(["run", cfg, "-o", out, "--quiet", "--model", files["model"]]) == 0
    ds = _dataset(out)
    # Cd, Cms and the crust drawn together around the fit, the soil's other fields as tested
    for name, var in (("wf34.Cms", "soil.Cms"), ("crust.F0", "crust.F0"), ("crust.h", "crust.h")):
        p = cal["params"][name]
        assert abs(float(np.median(ds[var].values)) - p["value"]) < 0.5 * p["stderr"] * \
            cal["birge_ratio"] + 1e-9 * p["value"], name
        assert ds[var].std() > 0
    desc = json.loads(ds.attrs["model_description"])
    assert desc["effects"] == ["crust"] and str(files["model"]) in ds.attrs["depends_on"]
    # the model file is part of what the result depends on: --resume knows it
    from penrisk.campaign import load_campaign
    a = load_campaign(cfg, model_file=files["model"])
    assert str(files["model"].resolve()) in dict(a.depends)
    assert a.hash != load_campaign(cfg, model_file=files["model"], values={"crust.h": 0.05}).hash


def test_risk_shift_shows_what_the_model_change_does(tmp_path, capsys):
    from penrisk.campaign.shift import risk_shift
    cfg = _campaign(tmp_path, '[soils.s]\npreset = "mars-dem"\n', "s = 1.0", samples=400,
                    chunk=200)
    base, hard = tmp_path / "base.nc", tmp_path / "hard.nc"
    assert _main(["run", cfg, "-o", base, "--quiet"]) == 0
    assert _main(["run", cfg, "-o", hard, "--quiet", "--effect", "depth_hardening",
                  "--set", "depth_hardening.h=0.3"]) == 0
    shift = risk_shift(base, hard, labels=("baseline", "hardening"))
    a, b = _dataset(base), _dataset(hard)
    p = shift["p_success"].sel(terrain="plain").values
    assert p[0] == pytest.approx(float(a["success"].mean()))
    assert p[1] == pytest.approx(float(b["success"].mean()))
    np.testing.assert_allclose(shift["depth_p99_m"].sel(terrain="plain").values,
                               [np.percentile(a["depth_m"], 99), np.percentile(b["depth_m"], 99)])
    assert shift["depth_p50_m"].values[1, 0] < 0.8 * shift["depth_p50_m"].values[0, 0]
    d = shift["delta_p_success"].sel(terrain="plain")
    assert float(d) == pytest.approx(p[1] - p[0])
    assert shift["delta_p_success_low"].sel(terrain="plain") <= d <= \
        shift["delta_p_success_high"].sel(terrain="plain")
    capsys.readouterr()
    png, js = tmp_path / "shift.png", tmp_path / "shift.json"
    assert _main(["query", hard, "--versus", base, "--plot", png, "--json", js]) == 0
    text = capsys.readouterr().out
    assert "base -> hard" in text and "plain" in text
    assert png.stat().st_size > 10_000
    assert json.loads(js.read_text())["p_success"][0][0] == pytest.approx(p[0])
    # results of different campaigns are refused
    other = _campaign(tmp_path, '[soils.s]\npreset = "mars-dem"\n', "s = 1.0",
                      samples=100, name="other")
    other_text = other.read_text().replace("depth_max_m = 0.85", "depth_max_m = 0.9")
    other.write_text(other_text)
    assert _main(["run", other, "-o", tmp_path / "o.nc", "--quiet"]) == 0
    assert _main(["query", hard, "--versus", tmp_path / "o.nc"]) == 2
    assert "judge success differently" in capsys.readouterr().err


def test_sensitivity_ranks_effect_parameters_like_any_input(tmp_path):
    from penrisk.campaign import load_campaign
    from penrisk.campaign.sensitivity import sobol_sensitivity
    # a force that grows with k, and a parameter the force never reads (a dummy)
    (tmp_path / "layer.py").write_text(textwrap.dedent('''\
        import penrisk

        @penrisk.effect(name="layer", params={"k": (1e4, 0.0, 1e5), "unused": (1.0, 0.0, 2.0)})
        def layer(z, v, theta):
            return theta[0] * z if v > 0.0 else 0.0
        '''))
    cfg = load_campaign(_campaign(
        tmp_path, '[soils.s]\npreset = "mars-dem"\n', "s = 1.0",
        '[model]\neffect_files = ["layer.py"]\n'
        '"layer.k" = {dist = "uniform", low = 0.0, high = 1e5}\n'
        '"layer.unused" = {dist = "uniform", low = 0.0, high = 2.0}\n'))
    res = sobol_sensitivity(cfg, n=128 if not FULL else 1024, n_resamples=49)
    assert set(res.input_names) == {"impact.v0_mps", "layer.k", "layer.unused"}
    assert res.index("depth_m", "layer.k") > 0.5
    assert abs(res.index("depth_m", "layer.unused")) < 1e-12


def _interrupted(tmp_path):
    """A campaign and the manifest an interrupted run of it left: ``(config path, result
    path, manifest path, manifest)``."""
    from penrisk.campaign import load_campaign
    from penrisk.campaign.runner import _write_manifest, partial_dir
    cfg_path = _campaign(tmp_path, '[soils.s]\npreset = "mars-dem"\n', "s = 1.0")
    out = tmp_path / "r.nc"
    part = partial_dir(out)
    part.mkdir()
    _write_manifest(part, load_campaign(cfg_path))
    return cfg_path, out, part / "manifest.json", json.loads((part / "manifest.json").read_text())


def test_resume_refuses_chunks_of_another_penrisk_version(tmp_path):
    from penrisk.campaign import ResumeError, load_campaign, run_campaign
    cfg_path, out, path, manifest = _interrupted(tmp_path)
    manifest["penrisk_version"] = "0.0.9"
    path.write_text(json.dumps(manifest))
    with pytest.raises(ResumeError, match=r"penrisk_version \(0.0.9 -> "):
        run_campaign(load_campaign(cfg_path), out, resume=True, progress=False)


def test_resume_refuses_chunks_of_other_model_code(tmp_path):
    """A development install keeps its version while its kernel changes: chunks computed
    by other core sources may hold other numbers, and are not mixed in."""
    from penrisk.campaign import ResumeError, load_campaign, run_campaign
    cfg_path, out, path, manifest = _interrupted(tmp_path)
    assert len(manifest["core_digest"]) == 16
    for digest in ("0123456789abcdef", None):  # another build; a manifest from before
        manifest["core_digest"] = digest
        path.write_text(json.dumps(manifest))
        with pytest.raises(ResumeError, match=r"penrisk's model code \(its core sources\) "
                           "changed"):
            run_campaign(load_campaign(cfg_path), out, resume=True, progress=False)


def test_diagnose_takes_a_model_file_as_its_base(calibrated, tmp_path):
    tmp, camp, _, files, cal = calibrated
    out = tmp_path / "d.json"
    # the decoy is tests/test_forward.py's, whose variant with the crust it compiles too
    assert _main(["diagnose", camp.path, "--model", files["model"], "--library",
                  "rate_strength", "--cv", 3, "--quiet", "--json", out]) == 0
    d = json.loads(out.read_text())
    assert d["baseline"]["effects"] == ["crust"]
    # the crust the file carries explains the data: its calibration starts from the fit
    # and stays at the noise level, and the decoy adds nothing
    assert d["baseline"]["score"] == pytest.approx(cal["score"], rel=0.02)
    assert [c["effect"] for c in d["candidates"]] == ["rate_strength"]
    assert not d["candidates"][0]["significant"]
