"""Presets, dotted overrides, TOML configs and the simulate/presets commands."""

import json

import pytest
import xarray as xr

import penrisk
from penrisk.cli import main
from penrisk.inputs import build_impact, parse_set
from penrisk.parameters import ParameterError


def test_set_overrides_any_parameter_by_dotted_name():
    imp = build_impact("lab", "wf34", 9.6, parse_set(["limiter.f_lim_N=3310", "soil.Cms=25",
                                                      "probe.m_prim_kg=30", "solver.dt_s=5e-6"]))
    assert imp.probe.limiter.f_lim_N == 3310.0
    assert imp.probe.limiter.k_ll_Npm == penrisk.presets.LAB.limiter.k_ll_Npm
    assert imp.soil.Cms == 25.0 and imp.probe.m_prim_kg == 30.0 and imp.solver.dt_s == 5e-6


def test_limiter_none_gives_a_rigid_payload():
    assert build_impact("lab", "wf34", 9.6, parse_set(["limiter=none"])).probe.limiter is None


def test_toml_file_then_set_then_arguments(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[probe]\npreset = "mml"\n[soil]\npreset = "mars-dem"\nCd = 1.1\n'
                   '[impact]\nv0_mps = 45.0\n[limiter]\nf_lim_N = 20000.0\n')
    imp = build_impact(config_file=cfg, sets=parse_set(["soil.Cd=1.2"]))
    assert imp.probe.name == "mml" and imp.soil.Cd == 1.2 and imp.v0_mps == 45.0
    assert imp.probe.limiter.f_lim_N == 20000.0 and imp.gravity == penrisk.G_MARS
    assert build_impact(v0_mps=50.0, config_file=cfg).v0_mps == 50.0


def test_unknown_key_names_it_and_suggests():
    with pytest.raises(ParameterError, match=r"unknown key 'limiter.flim_N' \(did you mean "
                                             r"'limiter.f_lim_N'\?\)"):
        build_impact("lab", "wf34", 9.6, parse_set(["limiter.flim_N=3000"]))


def test_toml_errors_name_the_file(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[soil]\nCmss = 3\n")
    with pytest.raises(ParameterError, match=r"bad.toml: unknown key 'soil.Cmss'"):
        build_impact("lab", "wf34", 9.6, config_file=cfg)
    cfg.write_text("[soil\n")
    with pytest.raises(ParameterError, match="bad.toml: not valid TOML"):
        build_impact("lab", "wf34", 9.6, config_file=cfg)


def test_impossible_values_are_refused():
    with pytest.raises(ParameterError, match=r"soil.nu = 0.7 is outside \[0, 0.5\)"):
        build_impact("lab", "wf34", 9.6, parse_set(["soil.nu=0.7"]))
    with pytest.raises(ParameterError, match=r"probe.m_prim_kg = -1.0 must be a positive number"):
        build_impact("lab", "wf34", 9.6, parse_set(["probe.m_prim_kg=-1"]))
    with pytest.raises(ParameterError, match=r"unknown probe preset 'labb' \(did you mean 'lab'\?\)"):
        build_impact("labb", "wf34", 9.6)
    with pytest.raises(ParameterError, match="no impact velocity"):
        build_impact("lab", "wf34")


def test_simulate_command_prints_writes_trace_plot_and_json(tmp_path, capsys):
    nc, png, js = tmp_path / "i.nc", tmp_path / "i.png", tmp_path / "i.json"
    rc = main(["simulate", "--probe", "lab", "--soil", "wf34", "--v0", "9.6", "--set",
               "limiter.f_lim_N=3310", "--plot", str(png), "--trace", str(nc), "--json", str(js)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "depth" in out and "payload peak" in out and "limiter crush" in out
    ds = xr.open_dataset(nc, engine="h5netcdf")
    for name, var in ds.variables.items():
        # a CF flag (bottomed, timed_out, diverged) carries flag_values instead of units
        assert ("units" in var.attrs or "flag_values" in var.attrs) and \
            "long_name" in var.attrs, name
    direct = penrisk.simulate(build_impact("lab", "wf34", 9.6, parse_set(["limiter.f_lim_N=3310"])))
    assert float(ds.depth_m) == direct.depth_m
    assert ds.sizes["time"] == direct.trace.sizes["time"]
    assert ds.attrs["limiter.f_lim_N"] == 3310.0
    ds.close()
    assert json.loads(js.read_text())["depth_m"] == direct.depth_m
    assert png.stat().st_size > 10_000


def test_simulate_bad_input_exits_2_with_the_message(capsys, tmp_path):
    assert main(["simulate", "--v0", "9.6", "--set", "soil.Cms=abc"]) == 2
    assert "soil.Cms = 'abc' is not a number" in capsys.readouterr().err
    assert main(["simulate", "--v0", "9.6", "--plot", str(tmp_path / "no" / "x.png")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["simulate", "--v0", "9.6", "--set", "solver.dt_s=1e-2"]) == 2
    assert "dt is too large for" in capsys.readouterr().err


def test_presets_command_lists_every_preset_with_source(capsys):
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    for name in list(penrisk.presets.PROBES) + list(penrisk.presets.SOILS):
        assert f"  {name}: " in out
    assert "Table 3" in out and "limiter.f_lim_N" in out
