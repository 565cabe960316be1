"""One schema of quantities: every place that names a quantity agrees with it, and the
files penrisk writes follow the CF conventions they claim (checked by tests/cf_check.py,
which parses units with UDUNITS through cf_units)."""


import cf_units
import numpy as np
import pytest

import penrisk
import penrisk.cli
from cf_check import cf_problems
from penrisk.core import layout
from penrisk.core.quantities import IN_G0, SCHEMA, quantity
from penrisk.measurements import read_drop_tests, shipped_drop_tests_path
from penrisk.measurements.droptests import SERIES_COLUMNS, SOIL_COLUMNS, TEST_COLUMNS
from penrisk.presets import LAB, WF34


def test_every_quantity_has_udunits_units_and_a_long_name():
    for q in SCHEMA.values():
        assert q.long_name, q.name
        unit = cf_units.Unit(q.units)  # raises on a string UDUNITS does not know
        assert q.units not in ("g0", "g", ""), q.name
        assert q.valid_min <= q.valid_max, q.name
        if q.name.endswith("_g") and not q.name.endswith("_kg"):
            # a deceleration: dimensionless, and the long_name says in what
            assert unit.is_dimensionless() and IN_G0 in q.long_name, q.name


def test_the_kernel_layout_is_the_schema():
    from penrisk.core.quantities import IMPACT_RESULTS, KERNEL_SCALE

    # the kernel's hand-written output order, mapped to result names, is the schema's
    kernel_name = {q: k for q, (k, _) in KERNEL_SCALE.items()}
    assert [kernel_name.get(q.name, q.name) for q in IMPACT_RESULTS] == list(layout.OUTPUTS)
    # units written out here, not read from the module under test
    assert [quantity(n).units for n in ("v0_mps", "k_ll_Npm", "rho_kgm3", "nu", "dt_s")] == [
        "m s-1", "N m-1", "kg m-3", "1", "s"]
    assert [t[0] for t in layout.TRACE][1:] == [
        "z_m", "v_mps", "y_m", "u_mps", "F_ms_N", "F_dd_N", "F_fr_N", "F_eff_N", "F_LL_N",
        "payload_g", "nose_g"]
    assert layout.G0 == 9.80665


def test_drop_test_columns_use_the_schema_units():
    checked = 0
    for col in (*TEST_COLUMNS, *SOIL_COLUMNS):
        if not col.units:  # text columns
            continue
        name = col.name.removesuffix("_sigma")
        assert name in SCHEMA, f"drop-test column {col.name} is no quantity of the schema"
        assert col.units == SCHEMA[name].units, col.name
        checked += 1
    for col in SERIES_COLUMNS:
        name = "series_t_s" if col.name == "t_s" else f"series_{col.name}"
        assert col.units == SCHEMA[name].units, col.name
        checked += 1
    assert checked > 15


def test_simulate_campaign_and_compare_name_results_alike():
    from penrisk.campaign.engine import Plan, variable_attrs
    from penrisk.campaign import load_campaign
    from penrisk.compare import UNITS
    from penrisk.simulate import RESULTS

    out = penrisk.simulate_batch({"v0_mps": [5.0, 9.6]}, base=penrisk.Impact(LAB, WF34, 5.0))
    assert set(out.data_vars) == set(RESULTS)
    assert "crush_mm" in RESULTS and "crush_m" not in RESULTS
    expected = {"depth_m": "m", "payload_peak_g": "1", "nose_peak_g": "1", "crush_mm": "mm",
                "t_stop_s": "s", "exposed_length_m": "m", "payload_pulse_s": "s",
                "energy_residual": "1", "n_steps": "1", "max_step_error_m": "m",
                "dt_min_s": "s", "dt_max_s": "s", "n_rejected": "1",
                "bottomed": None, "timed_out": None, "diverged": None,
                "tolerance_missed": None}  # flags: no units
    assert set(expected) == set(RESULTS)
    for name, units in expected.items():
        assert out[name].attrs.get("units") == units, name
    assert out["payload_peak_g"].attrs["long_name"].endswith("in units of standard gravity")
    assert out["v0_mps"].attrs["units"] == "m s-1"
    np.testing.assert_array_equal(out["v0_mps"].values, [5.0, 9.6])
    r = penrisk.simulate(penrisk.Impact(LAB, WF34, 9.6), trace=False)
    assert r.crush_mm == pytest.approx(float(out["crush_mm"][1]))
    cfg = load_campaign("mml_mars_reference")
    attrs = variable_attrs(Plan(cfg))
    for name in ("depth_m", "payload_peak_g", "nose_peak_g", "crush_mm", "t_stop_s"):
        assert attrs[name]["units"] == SCHEMA[name].units == UNITS.get(name, SCHEMA[name].units)


def test_simulate_trace_file_follows_cf(tmp_path):
    path = tmp_path / "t.nc"
    assert penrisk.cli.main(["simulate", "--probe", "lab", "--soil", "wf34", "--v0", "9.6",
                             "--trace", str(path)]) == 0
    assert cf_problems(path) == []


def test_drop_test_dataset_follows_cf():
    ds = read_drop_tests(shipped_drop_tests_path("paper-table5"))
    assert cf_problems(ds) == []
    assert ds["payload_peak_g"].attrs["units"] == "1"
    assert ds["soil_phi_deg"].attrs["units"] == "degree"


def test_the_checker_catches_what_was_wrong():
    # the units this schema replaced, held against the independent checker
    import xarray as xr
    bad = xr.Dataset({"payload_peak_g": ("x", [1.0], {"units": "g0", "long_name": "peak"}),
                      "flag": ("x", np.array([1], np.int8), {"units": "", "long_name": "f",
                                                               "flag_values": [0, 1],
                                                               "flag_meanings": "a"})})
    found = cf_problems(bad)
    assert any("gram" in p for p in found) and any("meanings" in p for p in found)
    assert any("Conventions" in p for p in found)


def test_a_batch_row_derives_its_hard_stop_and_step_from_its_own_inputs():
    # The same impact must give the same row whether it comes from an Impact or a column.
    import dataclasses

    from penrisk.core.layout import DT, K_STOP
    from penrisk.rows import impact_row, rows_from_table

    base = penrisk.Impact(LAB, WF34, 9.6, solver=penrisk.Solver(depth_tol_m=1e-6))
    rows = rows_from_table({"k_ll_Npm": [1e5, 1e7]}, base)
    for k_ll, row in zip((1e5, 1e7), rows):
        limiter = dataclasses.replace(LAB.limiter, k_ll_Npm=k_ll)
        one = impact_row(dataclasses.replace(base, probe=dataclasses.replace(LAB, limiter=limiter)))
        assert row[K_STOP] == one[K_STOP] == 50.0 * k_ll
        assert row[DT] == one[DT]
