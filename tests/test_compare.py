"""``compare``: measured against predicted, on campaigns written from the kernel itself
(zero error), with a wrong coefficient (the comparison can fail), and on the shipped
paper Table 5."""

import dataclasses
import importlib
import json
import math

import numpy as np
import pytest

import penrisk
import penrisk.cli
from penrisk.compare import QUANTITIES, compare_drop_tests, predict_drop_tests
from penrisk.plotting.compare import plot_compare
from penrisk.empirical.young import young_depth_m
from penrisk.measurements import (
    drop_test_impacts,
    read_drop_tests,
    read_soils,
    shipped_drop_test_names,
    write_drop_tests,
)
from penrisk.parameters import Soil

SOILS = {
    "sand-a": Soil(rho_kgm3=1400.0, E_Pa=15e6, nu=0.3, mu=0.39, phi_deg=32.0, Cd=0.8,
                   Cms=20.0, name="sand-a"),
    "sand-b": Soil(rho_kgm3=1600.0, E_Pa=30e6, nu=0.3, mu=0.5, phi_deg=36.0, Cd=1.2,
                   Cms=35.0, S_number=6.0, name="sand-b"),
}
# (test_id, soil, v0 [m/s], f_lim [N]); T06's weak limiter crushes
TESTS = [("T01", "sand-a", 3.1, 6240.0), ("T02", "sand-a", 6.2, 6240.0),
         ("T03", "sand-a", 9.6, 6240.0), ("T04", "sand-b", 4.3, 6240.0),
         ("T05", "sand-b", 9.6, 3310.0), ("T06", "sand-a", 9.6, 1500.0)]
SERIES_TESTS = ("T03", "T05")
EVERY = 10  # series sampled at every 10th kernel record


def _inputs_table():
    return {"tests": [{"test_id": t, "soil": s, "v0_mps": v, "m_prim_kg": 33.2,
                       "m_payload_kg": 22.2, "f_lim_N": f} for t, s, v, f in TESTS],
            "soils": SOILS}


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """A campaign whose measurements are the kernel's own predictions, written to CSV."""
    root = tmp_path_factory.mktemp("synthetic")
    path = write_drop_tests(_inputs_table(), root / "camp")
    # Build the impacts exactly as compare does (from the campaign as read back).
    impacts = drop_test_impacts(read_drop_tests(path))
    table = _inputs_table()
    series = {}
    for row, impact in zip(table["tests"], impacts):
        tid = row["test_id"]
        r = penrisk.simulate(impact, trace=tid in SERIES_TESTS)
        row.update(depth_m=r.depth_m, payload_peak_g=r.payload_peak_g,
                   nose_peak_g=r.nose_peak_g, crush_mm=r.crush_mm)
        if r.trace is not None:
            tr = r.trace.isel(time=slice(None, None, EVERY))
            series[tid] = {"t_s": tr["time"].values, "payload_g": tr["payload_g"].values,
                           "nose_g": tr["nose_g"].values, "depth_m": tr["z_m"].values}
    table["series"] = series
    write_drop_tests(table, path, overwrite=True)
    return path


def test_self_consistent_campaign_has_zero_error(synthetic, monkeypatch):
    calls = []
    api = importlib.import_module("penrisk.simulate")  # the module; penrisk.simulate is the function
    run_rows = api.run_rows
    monkeypatch.setattr(api, "run_rows",
                        lambda *a, **k: calls.append(1) or run_rows(*a, **k))
    result = compare_drop_tests(synthetic)
    assert len(calls) == 1  # one kernel call for every test, traces included

    assert set(result.rmse) == set(QUANTITIES) | {"series_payload_g", "series_nose_g",
                                                  "series_depth_m"}
    assert result.rmse["depth_m"] < 1e-9
    for q in ("payload_peak_g", "nose_peak_g", "crush_mm"):
        assert result.rmse[q] < 1e-9, q
    for q in ("series_payload_g", "series_nose_g", "series_depth_m"):
        assert result.rmse[q] < 1e-9, q
    ds = result.dataset
    assert ds["predicted_crush_mm"].sel(test_id="T06") > 1.0  # the crush is compared too
    # every measured sample has a prediction, on both traced tests
    n_samples = int(np.isfinite(ds["series_payload_g"].values).sum())
    assert result.rmse_n["series_payload_g"] == n_samples > 2 * 50
    np.testing.assert_allclose(ds["predicted_series_depth_m"].sel(test_id="T05").dropna("time"),
                               ds["series_depth_m"].sel(test_id="T05").dropna("time"),
                               rtol=0, atol=1e-12)
    assert result.excluded == []
    d = result.to_json_dict()
    assert d["rmse"]["depth_m"] < 1e-9 and d["model"] == "baseline"
    assert d["tests"][0]["depth_m"]["measured"] == pytest.approx(
        d["tests"][0]["depth_m"]["predicted"], abs=1e-12)


def test_predict_campaign_dataset(synthetic):
    ds = read_drop_tests(synthetic)
    pred = predict_drop_tests(ds)
    for v in ("predicted_depth_m", "predicted_payload_peak_g", "predicted_nose_peak_g",
              "predicted_crush_mm", "bottomed", "timed_out", "diverged",
              "predicted_series_payload_g", "predicted_series_nose_g",
              "predicted_series_depth_m"):
        a = pred[v].attrs
        # a CF flag carries flag_values instead of units
        assert v in pred and ("units" in a or "flag_values" in a) and "long_name" in a, v
    assert pred["predicted_series_payload_g"].dims == ("test", "time")
    # no series measured for T01: its predicted series is all NaN
    assert np.isnan(pred["predicted_series_payload_g"].sel(test_id="T01")).all()
    no_trace = predict_drop_tests(ds, trace=False)
    np.testing.assert_array_equal(no_trace["predicted_depth_m"], pred["predicted_depth_m"])
    assert np.isnan(no_trace["predicted_series_depth_m"]).all()


def test_wrong_cd_shows_an_error(synthetic, tmp_path):
    ds = read_drop_tests(synthetic)
    soils = {k: dataclasses.replace(s, Cd=1.2 * s.Cd) for k, s in read_soils(synthetic).items()}
    changed = write_drop_tests(ds, tmp_path / "wrong-cd", soils=soils)
    result = compare_drop_tests(changed)
    assert result.rmse["depth_m"] > 1e-3
    assert result.rmse["series_depth_m"] > 1e-4
    # the same through the soils argument, without writing a campaign
    again = compare_drop_tests(synthetic, soils=soils)
    assert again.rmse["depth_m"] == pytest.approx(result.rmse["depth_m"], rel=1e-12)


def test_timed_out_prediction_is_flagged_and_left_out(synthetic):
    result = compare_drop_tests(synthetic, t_max_s=0.1)  # the sand-a tests stop later
    ds = result.dataset
    out = set(result.excluded)
    assert "T03" in out and "T04" not in out
    assert bool(ds["timed_out"].sel(test_id="T03"))
    assert result.rmse_n["depth_m"] == len(TESTS) - len(out)
    assert result.rmse["depth_m"] < 1e-9  # the valid tests still match exactly
    row = next(line for line in result.table().splitlines() if line.startswith("T03 "))
    assert "TIMED-OUT*" in row
    t03 = next(t for t in result.to_json_dict()["tests"] if t["test_id"] == "T03")
    assert t03["flags"]["timed_out"] and not t03["in_rmse"]


def test_young_depth_where_soil_has_an_S_number(synthetic):
    result = compare_drop_tests(synthetic)
    ds = result.dataset
    d = {t["test_id"]: t for t in result.to_json_dict()["tests"]}
    for tid, soil, v0, _ in TESTS:
        if SOILS[soil].S_number is None:
            assert np.isnan(ds["young_depth_m"].sel(test_id=tid))
            assert "young_depth_m" not in d[tid]
            continue
        expected = young_depth_m(33.2 + 22.2, 0.2, v0, SOILS[soil].S_number, 0.28)
        assert float(ds["young_depth_m"].sel(test_id=tid)) == pytest.approx(expected, rel=1e-12)
        assert d[tid]["young_depth_m"] == pytest.approx(expected, rel=1e-12)
    assert "Young" in result.table()


def test_paper_table5(tmp_path, monkeypatch):
    from penrisk.measurements import shipped_drop_tests_path

    result = compare_drop_tests(shipped_drop_tests_path("paper-table5"))
    d = result.to_json_dict()
    json.dumps(d, allow_nan=False)  # NaN became null
    tests = {t["test_id"]: t for t in d["tests"]}
    assert len(tests) == 15
    for t in tests.values():
        for q in QUANTITIES:
            assert set(t[q]) == {"measured", "predicted"}
        assert set(t["flags"]) == {"bottomed", "timed_out", "diverged"}
    assert tests["T12"]["depth_m"]["measured"] is None
    assert tests["T12"]["depth_m"]["predicted"] > 0
    assert tests["T00"]["payload_peak_g"]["measured"] is None
    assert {"depth_m", "payload_peak_g", "crush_mm"} <= set(d["rmse"])
    assert d["rmse_n"]["depth_m"] == 14  # T12 has no measured depth
    text = result.table()
    assert "T12" in text and "RMSE" in text

    # The CLI (only this subcommand registered, so other subcommands' state cannot break it)
    monkeypatch.setattr(penrisk.cli, "COMMANDS", {"compare": "penrisk.cli.compare"})
    out_json, out_png = tmp_path / "c.json", tmp_path / "c.png"
    rc = penrisk.cli.main(["compare", "paper-table5", "--json", str(out_json),
                           "--plot", str(out_png)])
    assert rc == 0
    written = json.loads(out_json.read_text(), parse_constant=lambda c: pytest.fail(c))
    assert written["tests"][12]["test_id"] == "T12"
    assert written["tests"][12]["depth_m"]["measured"] is None
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.json", "c.png"]  # no temp files


def test_plot_with_series(synthetic, tmp_path):
    fig = plot_compare(compare_drop_tests(synthetic), tmp_path / "s.png")
    assert len(fig.axes) > 4  # the four panels and the time series'
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    assert [p.name for p in tmp_path.iterdir()] == ["s.png"]


def test_cli_missing_directory(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(penrisk.cli, "COMMANDS", {"compare": "penrisk.cli.compare"})
    missing = tmp_path / "no-such-campaign"
    rc = penrisk.cli.main(["compare", str(missing)])
    assert rc == 2
    err = capsys.readouterr().err
    assert str(missing) in err
    for name in shipped_drop_test_names():
        assert name in err


def test_cli_directory_path(synthetic, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(penrisk.cli, "COMMANDS", {"compare": "penrisk.cli.compare"})
    assert penrisk.cli.main(["compare", str(synthetic), "--json", str(tmp_path / "x.json")]) == 0
    out = capsys.readouterr().out
    assert "series_depth_m" in out and "T06" in out
    d = json.loads((tmp_path / "x.json").read_text())
    assert all(v < 1e-9 for v in d["rmse"].values())
    assert not math.isnan(d["tests"][0]["depth_m"]["predicted"])
