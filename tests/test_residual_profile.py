"""The residual force as a profile in depth and velocity (``penrisk.calibration.profile``).

Campaigns written by the kernel with a force hidden in them that no low-order polynomial
describes (a thin strong surface layer; a hard lens at one depth), written here as user
effects so that the test knows the hidden force exactly.  The baseline is calibrated, and
the profile of the force it misses must sit where the hidden force sits, with its size:
after the robust soil refit the profile is the hidden force averaged over each bin (the
refit gives back the true Cd and Cms, which the calibration had moved to absorb part of
it); as calibrated it is that force minus what the calibrated Cd, Cms took up (a deficit
deep down where Cms was raised).  With nothing hidden no bin is significant; without
accelerometer traces the profile says what the summary values can and cannot tell.

Small in CI (10 tests, 1 ms trace samples); ``PENRISK_TEST_SIZE=full`` runs 16 tests at
0.5 ms.
"""

import json
import textwrap

import numpy as np
import pytest

from conftest import FULL
from penrisk.calibration import calibrate, diagnose, plot_diagnosis, synthetic_campaign
from penrisk.calibration.profile import (
    describe_profile, polynomial_check, residual_profile,
)
from penrisk.effects.registry import Model
from penrisk.effects.user import load_effects_file

N_TESTS = 16 if FULL else 10
SERIES_DT_S = 5e-4 if FULL else 1e-3
CV = "loo" if FULL else 3
EDGE_WIDTH_M = 0.004
"""Width of the hidden forces' logistic edges [m]: steep, yet smooth for the integrator."""

CRUST_F0_N, CRUST_H_M = 3000.0, 0.05
LENS_F_N, LENS_TOP_M, LENS_BOTTOM_M = 3000.0, 0.15, 0.20

# The hidden forces, as the kernel sees them (a user effect file) ...
LAYERS = textwrap.dedent(f'''\
    import math
    import penrisk

    @penrisk.effect(name="profile_test_crust",
                    params={{"F0": (1000.0, 0.0, 5e4), "h": (0.05, 0.005, 0.5)}},
                    reference="test effect: a thin strong surface layer")
    def profile_test_crust(z, v, theta):
        # F0 above depth h, a logistic step {EDGE_WIDTH_M} m wide
        if v <= 0.0:
            return 0.0
        return theta[0] / (1.0 + math.exp((z - theta[1]) / {EDGE_WIDTH_M}))

    @penrisk.effect(name="profile_test_lens",
                    params={{"F": (1000.0, 0.0, 5e4), "top": (0.15, 0.0, 1.0),
                             "bottom": (0.2, 0.0, 1.0)}},
                    reference="test effect: a hard lens between two depths")
    def profile_test_lens(z, v, theta):
        if v <= 0.0:
            return 0.0
        return theta[0] * (1.0 / (1.0 + math.exp((theta[1] - z) / {EDGE_WIDTH_M}))
                           - 1.0 / (1.0 + math.exp((theta[2] - z) / {EDGE_WIDTH_M})))
    ''')


# ... and the same forces in numpy, to compare the profiles with
def crust_force(z):
    return CRUST_F0_N / (1.0 + np.exp((z - CRUST_H_M) / EDGE_WIDTH_M))


def lens_force(z):
    return LENS_F_N * (1.0 / (1.0 + np.exp((LENS_TOP_M - z) / EDGE_WIDTH_M))
                       - 1.0 / (1.0 + np.exp((LENS_BOTTOM_M - z) / EDGE_WIDTH_M)))


def bin_average(force, lo, hi):
    """The hidden force averaged over each depth bin [N]."""
    return np.array([np.mean(force(np.linspace(a, b, 401))) for a, b in zip(lo, hi)])


def total_se(prof, after=True):
    key = "force_after_soil_refit" if after else "force"
    return np.hypot(np.asarray(prof[f"{key}_se_N"], dtype=float),
                    np.asarray(prof[f"{key}_se_coefficients_N"], dtype=float))


def assert_profile_is_the_hidden_force(prof, force, size_N, inside, clear):
    """Significantly positive in the bins ``inside`` the hidden force, nothing significant
    in the bins ``clear`` of it, and of its size bin by bin: once Cd and Cms are refitted
    around it, what is left is the hidden force itself (bins of 3 tests or more)."""
    lo, hi = np.array(prof["depth_lo_m"]), np.array(prof["depth_hi_m"])
    f_after = np.array(prof["force_after_soil_refit_N"], dtype=float)
    sig = np.array(prof["significant_after_soil_refit"])
    assert inside.any() and sig[inside].all() and (f_after[inside] > 0).all()
    assert not sig[clear].any(), list(zip(prof["depth_m"], f_after, prof["p_after_soil_refit"]))
    expected = bin_average(force, lo, hi)
    se = total_se(prof)
    ok = np.array(prof["n_tests"]) >= 3
    assert np.all(np.abs(f_after[ok] - expected[ok]) <= 4 * se[ok] + 0.03 * size_N), \
        list(zip(prof["depth_m"], f_after, expected, se))


@pytest.fixture(scope="module")
def effects(tmp_path_factory):
    f = tmp_path_factory.mktemp("profile_effects") / "layers.py"
    f.write_text(LAYERS)
    return {e.name: e for e in load_effects_file(f)}


@pytest.fixture(scope="module")
def crust(effects, tmp_path_factory):
    camp = synthetic_campaign(tmp_path_factory.mktemp("profile") / "crust",
                              effect=effects["profile_test_crust"], theta=[CRUST_F0_N, CRUST_H_M],
                              n_tests=N_TESTS, seed=3, series_dt_s=SERIES_DT_S)
    # the library is left out to keep the test short: the profile is the baseline's
    return camp, diagnose(camp.path, cv=CV, library=False)


def test_surface_layer_sits_in_the_top_bins(crust):
    camp, d = crust
    prof = d.residual_profile
    assert prof["available"]
    lo, hi = np.array(prof["depth_lo_m"]), np.array(prof["depth_hi_m"])
    deep = lo >= CRUST_H_M + 5 * EDGE_WIDTH_M
    assert_profile_is_the_hidden_force(prof, crust_force, CRUST_F0_N,
                                       inside=hi <= CRUST_H_M + 1e-9, clear=deep)
    expected = bin_average(crust_force, lo, hi)
    ok = np.array(prof["n_tests"]) >= 3
    # the refit gives the true soil coefficients back (the calibration had moved them)
    for soil, c in prof["soil_refit"].items():
        assert c["Cms_refit"] == pytest.approx(camp.truth[f"{soil}.Cms"], rel=0.05)
        assert c["Cd_refit"] == pytest.approx(camp.truth[f"{soil}.Cd"], rel=0.2)
    # as calibrated: the layer's force less what the calibrated Cms took up, a deficit
    # below the layer where the calibration raised Cms to make up for it
    f_raw = np.array(prof["force_N"], dtype=float)
    assert prof["significant"][0] and f_raw[0] == pytest.approx(expected[0], rel=0.3)
    raised = [s for s in prof["soil_refit"] if d.baseline.soils[s].Cms > camp.truth[f"{s}.Cms"]]
    assert raised and np.nanmean(f_raw[deep & ok]) < 0
    # a smooth shape does not follow it: the profile departs from every cubic
    assert prof["polynomial_check"]["departs"]


def test_surface_layer_verdict_names_the_top_centimetres(crust):
    _, d = crust
    words = describe_profile(d.residual_profile)
    assert words.startswith("the missing resistance sits in the top 5 cm"), words
    assert "nothing significant below" in words
    assert "top 5 cm" in d.verdict and "missing resistance" in d.verdict, d.verdict
    assert "growing like 1" not in d.verdict
    # the size is in the verdict, in kN, within 10 % of the hidden layer's average
    expected = bin_average(crust_force, [0.0], [CRUST_H_M])[0]
    kn = float(d.verdict.split("top 5 cm (about ")[1].split(" kN")[0])
    assert kn * 1e3 == pytest.approx(expected, rel=0.1)


def test_diagnose_json_and_plot(crust, tmp_path):
    _, d = crust
    j = d.to_json_dict()
    json.dumps(j, allow_nan=False)
    prof, vel = j["residual_profile"], j["residual_profile_velocity"]
    assert set(prof) >= {"depth_m", "force_N", "force_se_N", "n_tests", "significant",
                         "curves", "available"}
    assert set(vel) >= {"velocity_mps", "force_N", "force_se_N", "n_tests", "significant"}
    assert (len(prof["depth_m"]) == len(prof["force_N"]) == len(prof["force_se_N"])
            == len(prof["n_tests"]))
    assert len(vel["velocity_mps"]) == len(vel["force_N"]) == len(vel["n_tests"])
    # the SE is null (NaN) exactly where fewer than 2 tests reach a bin
    assert all((se is None) == (n < 2) for se, n in zip(prof["force_se_N"], prof["n_tests"]))
    # force-penetration curves, measured and predicted, one per usable test
    assert len(prof["curves"]) == len(prof["tests_used"]) >= 2
    c = prof["curves"][0]
    assert len(c["measured"]["depth_m"]) == len(c["measured"]["force_N"]) > 10
    assert len(c["predicted"]["depth_m"]) == len(c["predicted"]["force_N"]) > 10
    assert "residual force profile" in d.table()
    plot_diagnosis(d, tmp_path / "d.png")
    assert (tmp_path / "d.png").read_bytes()[:4] == b"\x89PNG"


def test_lens_is_located_at_its_depth(effects, tmp_path):
    camp = synthetic_campaign(tmp_path / "lens", effect=effects["profile_test_lens"],
                              theta=[LENS_F_N, LENS_TOP_M, LENS_BOTTOM_M], n_tests=N_TESTS,
                              seed=3, series_dt_s=SERIES_DT_S)
    base = calibrate(camp.path, cv=None)
    prof = residual_profile(base)
    lo, hi = np.array(prof["depth_lo_m"]), np.array(prof["depth_hi_m"])
    assert_profile_is_the_hidden_force(
        prof, lens_force, LENS_F_N,
        inside=(lo >= LENS_TOP_M - 1e-9) & (hi <= LENS_BOTTOM_M + 1e-9),
        clear=(hi <= LENS_TOP_M - 5 * EDGE_WIDTH_M) | (lo >= LENS_BOTTOM_M + 5 * EDGE_WIDTH_M))
    loc = prof["localisation"]["runs"][0]
    assert (loc["core_from_m"], loc["core_to_m"]) == pytest.approx((LENS_TOP_M, LENS_BOTTOM_M))
    assert loc["sign"] == 1
    words = describe_profile(prof)
    assert words.startswith("the missing resistance sits between 15 cm and 20 cm depth"), words
    assert "nothing significant above or below" in words
    # once the model has the lens (an effect switched on), the profile comes from that
    # model's own traces and nothing is missing any more
    with_lens = calibrate(camp.path, Model([effects["profile_test_lens"]]), cv=None,
                          start={"profile_test_lens.F": 2000.0, "profile_test_lens.top": 0.14,
                                 "profile_test_lens.bottom": 0.21})
    p2 = residual_profile(with_lens)
    assert p2["model"] == with_lens.model.name != base.model.name
    assert not any(p2["significant"]) and not any(p2["significant_after_soil_refit"]), \
        list(zip(p2["depth_m"], p2["force_N"], p2["p"]))
    assert np.nanmax(np.abs(np.array(p2["force_N"], dtype=float))) < 0.1 * LENS_F_N


def test_no_hidden_force_no_significant_bin(tmp_path):
    # Bonferroni over the bins of each profile keeps the chance of any significant bin by
    # chance at 5 % per profile (and the bins share tests, which only makes it rarer)
    camp = synthetic_campaign(tmp_path / "plain", n_tests=N_TESTS, seed=11,
                              series_dt_s=SERIES_DT_S)
    prof = residual_profile(calibrate(camp.path, cv=None))
    assert prof["available"]
    for block in (prof, prof["velocity"]):
        assert block["bonferroni_bins"] >= 5
        assert not any(block["significant_after_soil_refit"])
        assert not any(block["significant"])
    # and the force left is small beside the soil's (a few kN): below 2 % of the largest
    # measured force, where at least 3 tests reach the bin
    f = np.array(prof["force_after_soil_refit_N"], dtype=float)[np.array(prof["n_tests"]) >= 3]
    f_max = max(max(c["measured"]["force_N"]) for c in prof["curves"])
    assert np.max(np.abs(f)) < 0.02 * f_max
    assert not prof["polynomial_check"]["departs"]
    assert describe_profile(prof).startswith("the depth profile of the missing force has no bin")


def test_without_traces_the_profile_says_what_summary_values_cannot_tell(effects, tmp_path):
    camp = synthetic_campaign(tmp_path / "summary", effect=effects["profile_test_crust"],
                              theta=[CRUST_F0_N, CRUST_H_M], n_tests=N_TESTS, seed=3,
                              series=False)
    d = diagnose(camp.path, cv=CV, library=False, residual_terms=False)
    j = d.to_json_dict()
    json.dumps(j, allow_nan=False)
    for key in ("residual_profile", "residual_profile_velocity"):
        assert j[key]["available"] is False and "time series" in j[key]["reason"]
    assert "cannot be located in depth" in d.verdict
    assert "summary values" in d.verdict
    assert "not available" in d.table()
    plot_diagnosis(d, tmp_path / "d.png")
    assert (tmp_path / "d.png").read_bytes()[:4] == b"\x89PNG"
    # depth traces only, no accelerometers: no measured force either
    camp = synthetic_campaign(tmp_path / "depth_only", n_tests=4, seed=1,
                              series_signals=("depth_m",), series_dt_s=SERIES_DT_S)
    prof = residual_profile(calibrate(camp.path, cv=None))
    assert prof["available"] is False and "accelerometer" in prof["reason"]
    assert polynomial_check(prof) is None and describe_profile(prof) is None
    assert "cannot be located in depth" in prof["summary_values"]
