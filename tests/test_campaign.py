"""Measurement campaigns: the shipped Table 5, round trips, and one test per error class."""

import csv
import io
import math

import numpy as np
import pytest
import xarray as xr

from penrisk.measurements import (
    DropTestError,
    drop_test_impacts,
    read_drop_tests,
    read_soils,
    shipped_drop_tests_path,
    write_drop_tests,
)
from penrisk.parameters import Soil
from penrisk.presets import LAB, SYAR, WF34

TESTS = """\
test_id,soil,v0_mps,m_prim_kg,m_payload_kg,f_lim_N,stones,depth_m,depth_m_sigma,notes
T01,sand,9.6,33.2,22.2,6240,none,0.6,0.02,first
T02,sand,6.2,33.2,22.2,none,radius_single,0.5,,"no limiter, rigid"
T03,sand,4.3,33.2,22.2,3310,,,,
"""
SOILS = """\
soil,rho_kgm3,E_Pa,nu,mu,phi_deg,Cd,Cms
sand,1400,15e6,0.3,0.39,32,1.4,30
"""
SERIES = """\
t_s,payload_g,nose_g
0.0,0.0,0.0
0.001,5.0,
0.002,7.5,8.0
"""


def set_cell(text, row, column, value):
    """``text`` with data row ``row`` (1-based) of ``column`` set to ``value``."""
    rows = list(csv.reader(io.StringIO(text)))
    rows[row][rows[0].index(column)] = value
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(rows)
    return out.getvalue()


def make(tmp_path, tests=TESTS, soils=SOILS, series=None, name="camp"):
    path = tmp_path / name
    path.mkdir()
    if tests is not None:
        (path / "tests.csv").write_text(tests)
    if soils is not None:
        (path / "soils.csv").write_text(soils)
    for tid, text in (series or {}).items():
        (path / "series").mkdir(exist_ok=True)
        (path / "series" / f"{tid}.csv").write_text(text)
    return path


def error_of(path):
    with pytest.raises(DropTestError) as info:
        read_drop_tests(path)
    return str(info.value)


# --------------------------------------------------------------------- shipped Table 5

def test_shipped_table5_reads():
    ds = read_drop_tests(shipped_drop_tests_path("paper-table5"))
    assert ds.sizes["test"] == 15
    assert list(ds["test_id"].values) == [f"T{i:02d}" for i in range(15)]
    assert np.isnan(ds.sel(test_id="T12")["depth_m"].item())
    assert ds.sel(test_id="T13")["depth_m"].item() == 0.315
    assert ds.sel(test_id="T14")["depth_m"].item() == 0.377
    assert ds.sel(test_id="T10")["crush_mm"].item() == 14.3
    assert ds.sel(test_id="T12")["crush_mm"].item() == 86.4
    assert ds.sel(test_id="T10")["payload_peak_g"].item() == 29.0
    assert ds.sel(test_id="T03")["nose_peak_g"].item() == 13.0
    assert list(ds["f_lim_N"].values[11:13]) == [3310.0, 3310.0]
    assert ds["has_limiter"].values.all()
    assert list(ds["soil"].values[9:11]) == ["syar-compacted", "syar-compacted"]
    assert ds.sel(test_id="T05")["stones"].item() == "radius_single"
    assert ds.sel(test_id="T06")["stones"].item() == "radius_double"
    assert ds.sel(test_id="T13")["stone_diameter_m"].item() == 0.2
    assert ds.sizes["time"] == 0 and not ds["has_series"].values.any()
    # defaults are the lab probe
    assert (ds["k_ll_Npm"] == LAB.limiter.k_ll_Npm).all()
    assert (ds["stroke_mm"] == 86.4).all() and (ds["body_length_m"] == 0.88).all()
    for var in ds.variables:
        a = ds[var].attrs
        # text has no units, a flag carries flag_values (CF)
        text = ds[var].dtype.kind in "USO"
        assert ("units" in a or "flag_values" in a or text) and "long_name" in a, var
    assert ds.attrs["campaign_name"] == "paper-table5"


def test_shipped_soils_match_presets():
    soils = read_soils(shipped_drop_tests_path())
    for name, preset in (("wf34", WF34), ("syar", SYAR)):
        s = soils[name]
        for f in ("rho_kgm3", "E_Pa", "nu", "mu", "phi_deg", "cohesion_Pa", "Cd", "Cms"):
            assert getattr(s, f) == getattr(preset, f), (name, f)
        assert s.S_number is None
    assert soils["syar-compacted"].Cms == 2 * SYAR.Cms
    impacts = drop_test_impacts(read_drop_tests(shipped_drop_tests_path()))
    assert len(impacts) == 15
    assert impacts[12].probe.limiter.f_lim_N == 3310.0
    assert math.isclose(impacts[0].probe.ogive_radius_m, LAB.ogive_radius_m)
    assert impacts[7].soil.Cms == SYAR.Cms


def test_unknown_shipped_campaign():
    with pytest.raises(DropTestError,
                       match=r"no shipped drop-test set 'paper-table' \(did you mean 'paper-table5'"):
        shipped_drop_tests_path("paper-table")


# --------------------------------------------------------------------- reading, writing

def test_synthetic_campaign_reads(tmp_path):
    ds = read_drop_tests(make(tmp_path, series={"T02": SERIES}))
    assert list(ds["has_limiter"].values) == [True, False, True]
    assert np.isnan(ds["f_lim_N"].values[1])
    assert np.isnan(ds["depth_m"].values[2]) and np.isnan(ds["depth_m_sigma"].values[1])
    assert np.isnan(ds["payload_peak_g"].values).all()  # column absent
    assert ds["stones"].values[2] == "none"  # empty -> default
    assert ds["notes"].values[1] == "no limiter, rigid"
    assert ds["soil_K0"].values[0] == pytest.approx(1 - math.sin(math.radians(32)))
    assert np.isnan(ds["soil_S_number"].values).all()
    assert ds.sizes["time"] == 3
    assert list(ds["has_series"].values) == [False, True, False]
    assert np.isnan(ds["series_t_s"].values[0]).all()
    np.testing.assert_array_equal(ds["series_payload_g"].values[1], [0.0, 5.0, 7.5])
    assert np.isnan(ds["series_nose_g"].values[1, 1])
    assert np.isnan(ds["series_depth_m"].values).all()
    impacts = drop_test_impacts(ds)
    assert impacts[1].probe.limiter is None


def test_round_trip(tmp_path):
    for src in (shipped_drop_tests_path(), make(tmp_path, series={"T02": SERIES, "T03": SERIES})):
        ds = read_drop_tests(src)
        out = write_drop_tests(ds, tmp_path / "out" / src.name)
        again = read_drop_tests(out)
        a, b = ds.copy(), again.copy()
        a.attrs, b.attrs = {}, {}  # campaign_path differs; variable attrs must not
        xr.testing.assert_identical(a, b)
        assert again.attrs["campaign_name"] == ds.attrs["campaign_name"]
        with pytest.raises(DropTestError, match="already holds a drop-test set"):
            write_drop_tests(ds, out)
        write_drop_tests(again, out, overwrite=True)


def test_write_table(tmp_path):
    table = {
        "tests": [{"test_id": "A", "soil": "loam", "v0_mps": 50.0, "m_prim_kg": 20.0,
                   "m_payload_kg": 10.0, "f_lim_N": "none", "gravity_mps2": 3.73},
                  {"test_id": "B", "soil": "loam", "v0_mps": 60.0, "m_prim_kg": 20.0,
                   "m_payload_kg": 10.0, "f_lim_N": 24500.0, "depth_m": None}],
        "soils": {"loam": Soil(rho_kgm3=1500, E_Pa=1e7, nu=0.28, mu=0.5, Cd=math.nan,
                               Cms=math.nan, phi_deg=30.0)},
        "series": {"B": {"t_s": [0.0, 1e-3], "depth_m": [0.0, 0.06]}},
    }
    ds = read_drop_tests(write_drop_tests(table, tmp_path / "syn"))
    assert ds["gravity_mps2"].values.tolist() == [3.73, 9.80665]
    assert ds["series_depth_m"].values[1].tolist() == [0.0, 0.06]
    assert np.isnan(ds["soil_Cd"].values).all()


# --------------------------------------------------------------------- error classes

def test_missing_directory(tmp_path):
    assert "drop-test set directory does not exist" in error_of(tmp_path / "nowhere")


def test_missing_file(tmp_path):
    msg = error_of(make(tmp_path, soils=None))
    assert "soils.csv: file is missing" in msg and str(tmp_path) in msg


def test_unknown_column(tmp_path):
    tests = TESTS.replace("notes\n", "notes,dept_m\n", 1).replace("first\n", "first,1\n")
    tests = "\n".join(line + ("," if i > 1 and line else "") for i, line in
                      enumerate(tests.split("\n"), start=1))
    msg = error_of(make(tmp_path, tests=tests))
    assert "tests.csv: unknown column 'dept_m' (did you mean 'depth_m'?)" in msg


def test_missing_required_column(tmp_path):
    tests = "\n".join(",".join(c for j, c in enumerate(line.split(",")) if j != 2)
                      for line in TESTS.replace('"no limiter, rigid"', "x").split("\n"))
    msg = error_of(make(tmp_path, tests=tests))
    assert "tests.csv: required column 'v0_mps' is missing" in msg
    assert "column 'v0_mps': value" not in msg  # reported once, not once per row


def test_row_cell_count(tmp_path):
    tests = TESTS.replace("T03,sand,4.3,33.2,22.2,3310,,,,", "T03,sand,4.3,33.2,22.2,3310,,,")
    assert "tests.csv row 3: has 9 cells but the header has 10 columns" in error_of(
        make(tmp_path, tests=tests))


def test_duplicate_test_id(tmp_path):
    msg = error_of(make(tmp_path, tests=set_cell(TESTS, 3, "test_id", "T01")))
    assert ("tests.csv row 3 (test_id 'T01'), column 'test_id': value 'T01' duplicates "
            "row 1; test_id must be unique") in msg


def test_unknown_soil(tmp_path):
    msg = error_of(make(tmp_path, tests=set_cell(TESTS, 2, "soil", "snad")))
    assert ("tests.csv row 2 (test_id 'T02'), column 'soil': value 'snad' is not a soil of "
            in msg)
    assert "(did you mean 'sand'?); soils.csv has: sand" in msg


def test_non_numeric(tmp_path):
    msg = error_of(make(tmp_path, tests=set_cell(TESTS, 1, "v0_mps", "fast")))
    assert ("tests.csv row 1 (test_id 'T01'), column 'v0_mps': value 'fast' is not a number; "
            "it must be a positive number [m s-1]") in msg
    msg = error_of(make(tmp_path, tests=set_cell(TESTS, 3, "depth_m", "N/A"), name="b"))
    assert "column 'depth_m': value 'N/A' is not a number" in msg
    assert "leave the cell empty if it was not measured" in msg


@pytest.mark.parametrize("file, row, column, value, expected", [
    ("tests", 3, "m_prim_kg", "-2", "must be a positive number [kg]"),
    ("tests", 3, "m_payload_kg", "0", "must be a positive number [kg]"),
    ("tests", 3, "v0_mps", "0", "must be a positive number [m s-1]"),
    ("tests", 3, "f_lim_N", "-1", "must be a positive number [N] or 'none' for no limiter"),
    ("tests", 3, "depth_m_sigma", "-0.01", "must be a positive number [m]"),
    ("tests", 3, "depth_m", "-0.1", "must be a non-negative number [m]"),
    ("soils", 1, "nu", "0.5", "must be a number in [0, 0.5) [-]"),
    ("soils", 1, "rho_kgm3", "0", "must be a positive number [kg m-3]"),
    ("soils", 1, "E_Pa", "-15e6", "must be a positive number [Pa]"),
    ("soils", 1, "mu", "-0.1", "must be a non-negative number [-]"),
    ("soils", 1, "phi_deg", "95", "must be a number in [0, 90) [deg]"),
])
def test_impossible_value(tmp_path, file, row, column, value, expected):
    if file == "tests":
        path = make(tmp_path, tests=set_cell(TESTS, row, column, value))
        where = f"tests.csv row {row} (test_id 'T0{row}')"
    else:
        path = make(tmp_path, soils=set_cell(SOILS, row, column, value))
        where = f"soils.csv row {row} (soil 'sand')"
    msg = error_of(path)
    assert f"{where}, column '{column}': value '{value}' {expected}" in msg
    assert str(path) in msg


def test_example_message_from_brief(tmp_path):
    tests = set_cell(TESTS, 3, "m_prim_kg", "-2")
    assert ("tests.csv row 3 (test_id 'T03'), column 'm_prim_kg': value '-2' must be a "
            "positive number [kg]") in error_of(make(tmp_path, tests=tests))


def test_unknown_stones_label(tmp_path):
    msg = error_of(make(tmp_path, tests=set_cell(TESTS, 1, "stones", "radius_singel")))
    assert ("tests.csv row 1 (test_id 'T01'), column 'stones': value 'radius_singel' is not "
            "a stones label (did you mean 'radius_single'?); must be one of: none,") in msg


def test_inconsistent_rows(tmp_path):
    tests = TESTS.replace("stones,", "stones,stone_diameter_m,nose_length_m,", 1)
    tests = tests.replace(",none,0.6,", ",none,0.1,,0.6,").replace(",radius_single,",
                                                                ",radius_single,,0.95,")
    tests = tests.replace("T03,sand,4.3,33.2,22.2,3310,,", "T03,sand,4.3,33.2,22.2,3310,,,,")
    msg = error_of(make(tmp_path, tests=tests))
    assert ("tests.csv row 1 (test_id 'T01'), column 'stone_diameter_m': value '0.1' is "
            "given but stones is 'none'") in msg
    assert ("tests.csv row 2 (test_id 'T02'), column 'nose_length_m': value '0.95' is longer "
            "than body_length_m 0.88") in msg


def test_soil_without_phi_or_k0(tmp_path):
    msg = error_of(make(tmp_path, soils=set_cell(SOILS, 1, "phi_deg", "")))
    assert "soils.csv row 1 (soil 'sand'), columns 'phi_deg' and 'K0': both are empty" in msg


def test_series_for_unknown_test(tmp_path):
    msg = error_of(make(tmp_path, series={"T04": SERIES}))
    assert "series/T04.csv: no test with test_id 'T04' in tests.csv" in msg


def test_series_without_t_s(tmp_path):
    msg = error_of(make(tmp_path, series={"T01": SERIES.replace("t_s,", "time,", 1)}))
    assert "series/T01.csv: required column 't_s' is missing" in msg
    assert "unknown column 'time'" in msg


def test_series_not_increasing(tmp_path):
    msg = error_of(make(tmp_path, series={"T01": SERIES.replace("0.002,", "0.001,")}))
    assert ("series/T01.csv row 3 (test_id 'T01'), column 't_s': value '0.001' is not above "
            "the previous row's t_s 0.001; t_s must increase strictly [s]") in msg


def test_all_problems_reported_together(tmp_path):
    tests = set_cell(set_cell(TESTS, 1, "v0_mps", "-1"), 2, "m_payload_kg", "x")
    with pytest.raises(DropTestError) as info:
        read_drop_tests(make(tmp_path, tests=tests))
    assert len(info.value.problems) == 2
    assert str(info.value).startswith("2 problems:")


def test_impacts_need_cd_cms(tmp_path):
    soils = SOILS.replace(",Cd,Cms", "").replace(",1.4,30", "")
    ds = read_drop_tests(make(tmp_path, soils=soils))
    assert np.isnan(read_soils(tmp_path / "camp")["sand"].Cd)
    with pytest.raises(DropTestError) as info:
        drop_test_impacts(ds)
    msg = str(info.value)
    assert "soil 'sand' (tests T01, T02, T03) has no Cd and Cms" in msg
    assert "add Cd and Cms to soils.csv, or run calibrate" in msg
    calibrated = {"sand": Soil(rho_kgm3=1400, E_Pa=15e6, nu=0.3, mu=0.39, Cd=1.0, Cms=20.0,
                               phi_deg=32.0)}
    assert [i.soil.Cd for i in drop_test_impacts(ds, soils=calibrated)] == [1.0] * 3
