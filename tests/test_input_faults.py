"""Input faults that used to pass silently or mislead: wrong CSV delimiter, a series whose
time axis does not start at the impact (offset, or in milliseconds), and an overwrite that
destroyed a valid drop-test set before validating the new one."""

import numpy as np
import pytest
from conftest import HAND_PRIOR

from penrisk.measurements import DropTestError, read_drop_tests, read_soils, write_drop_tests

TESTS = """\
test_id,soil,v0_mps,m_prim_kg,m_payload_kg,f_lim_N,depth_m
T01,sand,9.6,33.2,22.2,6240,0.6
T02,sand,6.2,33.2,22.2,none,0.5
"""
SOILS = """\
soil,rho_kgm3,E_Pa,nu,mu,phi_deg,Cd,Cms
sand,1400,15e6,0.3,0.39,32,1.4,30
"""


def series_text(t, payload=None):
    payload = np.linspace(0.0, 10.0, len(t)) if payload is None else payload
    return "t_s,payload_g\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, payload))


def make(tmp_path, tests=TESTS, soils=SOILS, series=None, name="camp"):
    path = tmp_path / name
    path.mkdir()
    (path / "tests.csv").write_text(tests)
    (path / "soils.csv").write_text(soils)
    for tid, text in (series or {}).items():
        (path / "series").mkdir(exist_ok=True)
        (path / "series" / f"{tid}.csv").write_text(text)
    return path


def error_of(path):
    with pytest.raises(DropTestError) as info:
        read_drop_tests(path)
    return str(info.value)


# --------------------------------------------------------------------- 1. delimiter

@pytest.mark.parametrize("sep, word", [(";", ";-separated"), ("\t", "tab-separated")])
@pytest.mark.parametrize("which", ["tests.csv", "soils.csv", "series"])
def test_other_delimiter_is_named(tmp_path, sep, word, which):
    tests, soils, series = TESTS, SOILS, {"T01": series_text([0.0, 0.001, 0.002])}
    if which == "tests.csv":
        tests = tests.replace(",", sep)
    elif which == "soils.csv":
        soils = soils.replace(",", sep)
    else:
        series = {"T01": series["T01"].replace(",", sep)}
    path = make(tmp_path, tests, soils, series)
    msg = error_of(path)
    file = path / "series" / "T01.csv" if which == "series" else path / which
    assert f"{file} looks {word}: penrisk reads comma-separated CSV" in msg
    assert "unknown column" not in msg


def test_semicolon_soils_via_read_soils(tmp_path):
    path = make(tmp_path, soils=SOILS.replace(",", ";"))
    with pytest.raises(DropTestError, match=r"looks ;-separated: penrisk reads comma-separated"):
        read_soils(path)


def test_single_column_series_without_separator_still_reads(tmp_path):
    path = make(tmp_path, series={"T01": "t_s\n0.0\n0.001\n"})
    ds = read_drop_tests(path)
    assert bool(ds["has_series"].values[0])


# --------------------------------------------------------------------- 2. series time axis

def test_series_starting_at_impact_or_before_reads(tmp_path):
    t_pre = np.round(np.arange(-0.002, 0.05, 1e-4), 12)
    t_late = np.round(np.arange(5e-5, 0.05, 1e-4), 12)  # first sample within one spacing
    path = make(tmp_path, series={"T01": series_text(t_pre), "T02": series_text(t_late)})
    ds = read_drop_tests(path)
    assert ds["has_series"].values.all()
    # a fixed-length acquisition of a few seconds, at rest after the stop, is fine too
    t_long = np.round(np.arange(-0.5, 3.0, 1e-3), 9)
    path = make(tmp_path, series={"T01": series_text(t_long)}, name="long")
    assert bool(read_drop_tests(path)["has_series"].values[0])


def test_series_offset_from_impact_is_refused(tmp_path):
    t = np.round(0.5 + np.arange(0.0, 0.05, 1e-4), 12)
    path = make(tmp_path, series={"T01": series_text(t)})
    msg = error_of(path)
    assert f"{path / 'series' / 'T01.csv'} row 1 (test_id 'T01'), column 't_s'" in msg
    assert "0.5" in msg and "t_s = 0 is the impact" in msg


def test_series_in_milliseconds_is_refused_with_a_hint(tmp_path):
    t = np.round(np.arange(0.0, 50.0, 0.1), 9)  # 0..50 "s": really milliseconds
    path = make(tmp_path, series={"T01": series_text(t)})
    msg = error_of(path)
    assert f"{path / 'series' / 'T01.csv'} row {len(t)} (test_id 'T01'), column 't_s'" in msg
    assert "is t_s in milliseconds?" in msg


def test_series_that_ends_before_the_impact_is_refused(tmp_path):
    t = np.round(np.arange(-0.05, -0.01, 1e-4), 12)
    path = make(tmp_path, series={"T01": series_text(t)})
    assert "ends before the impact" in error_of(path)


# --------------------------------------------------------------------- 3. safe overwrite

def _table(v0=9.6, series=None):
    return {"tests": [{"test_id": "A", "soil": "sand", "v0_mps": v0, "m_prim_kg": 33.2,
                       "m_payload_kg": 22.2, "f_lim_N": 6240.0, "depth_m": 0.6}],
            "soils": [{"soil": "sand", "rho_kgm3": 1400.0, "E_Pa": 15e6, "nu": 0.3,
                       "mu": 0.39, "phi_deg": 32.0, "Cd": 1.4, "Cms": 30.0}],
            "series": series or {}}


def _snapshot(path):
    return {p.relative_to(path): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def test_failed_overwrite_leaves_the_old_set_untouched(tmp_path):
    path = tmp_path / "camp"
    write_drop_tests(_table(series={"A": {"t_s": [0.0, 0.001], "payload_g": [0.0, 3.0]}}),
                     path)
    (path / "README.md").write_text("keep me\n")
    before = _snapshot(path)
    with pytest.raises(DropTestError, match="v0_mps") as info:
        write_drop_tests(_table(v0=-1.0), path, overwrite=True)
    assert str(path) in str(info.value) and ".tmp" not in str(info.value)
    assert _snapshot(path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["camp"]  # no temporary left


def test_failed_write_to_a_new_directory_leaves_nothing(tmp_path):
    with pytest.raises(DropTestError):
        write_drop_tests(_table(v0=float("nan")), tmp_path / "new" / "camp")
    assert list(tmp_path.iterdir()) == []


def test_overwrite_replaces_the_set_and_keeps_other_files(tmp_path):
    path = tmp_path / "camp"
    write_drop_tests(_table(series={"A": {"t_s": [0.0, 0.001], "payload_g": [0.0, 3.0]}}),
                     path)
    (path / "README.md").write_text("keep me\n")
    write_drop_tests(_table(v0=5.0), path, overwrite=True)
    ds = read_drop_tests(path)
    assert float(ds["v0_mps"].values[0]) == 5.0 and not bool(ds["has_series"].values[0])
    assert (path / "README.md").read_text() == "keep me\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["camp"]


# --------------------------------------------------------------------- campaign configs
# Each of these crashed load_campaign with a TypeError, AttributeError, ValueError or
# OverflowError, or loaded silently into a campaign that could not run (NaN inputs, a NaN
# step); the property tests (test_properties.py) found most of them.

CONFIG = """\
[campaign]
samples = 10
seed = 1
[probe]
preset = "lab"
[impact]
v0_mps = {dist = "uniform", low = 3.0, high = 9.0}
[success]
depth_min_m = 0.2
depth_max_m = 0.8
payload_max_g = 30.0
[soils.sand]
preset = "wf34"
[soils.fit]
prior = "prior.toml"
[terrains.lab]
soils = {sand = 0.5, fit = 0.5}
"""
PRIOR = HAND_PRIOR
HUGE = "1" + "0" * 400  # a TOML integer beyond any float

BAD_CONFIGS = {
    # (file, old, new, message)
    "soil preset a table": ("config", 'preset = "wf34"', "preset = {a = 1}",
                            r"soils.sand.preset = \{'a': 1\}"),
    "probe preset a list": ("config", 'preset = "lab"', 'preset = ["lab"]',
                            r"probe.preset = \['lab'\]"),
    "dist a table": ("config", 'dist = "uniform"', "dist = {a = 1}",
                     r"impact.v0_mps: dist = \{'a': 1\} must be the name of a distribution"),
    "terrains not a table": ("config", "[terrains.lab]\nsoils = {sand = 0.5, fit = 0.5}\n", "",
                             r"\[terrains\] must be a table", "terrains = true\n"),
    "soils not a table": ("config", "[soils.sand]\npreset = \"wf34\"\n[soils.fit]\n"
                          "prior = \"prior.toml\"\n", "", r"\[soils\] must be a table",
                          "soils = 3\n"),
    "probe not a table": ("config", '[probe]\npreset = "lab"\n', "",
                          r"\[probe\] must be a table", 'probe = "lab"\n'),
    "design a list": ("config", "[campaign]", "design = [1.0]\n[campaign]",
                      r"\[design\] must be a table"),
    "design value a distribution": ("config", "[terrains.lab]",
                                    '[design]\n"limiter.f_lim_N" = [{dist = "uniform", '
                                    'low = 1.0, high = 2.0}]\n[terrains.lab]',
                                    r"design.limiter.f_lim_N = .* must be a non-empty list of "
                                    r"numbers"),
    "huge integer weight": ("config", "sand = 0.5", f"sand = {HUGE}",
                            r"terrains.lab.soils.sand = 1000* must be a finite number"),
    "huge integer in a distribution": ("config", "high = 9.0", f"high = {HUGE}",
                                       r"impact.v0_mps = .* is too large for a number"),
    "NaN impact speed": ("config", 'v0_mps = {dist = "uniform", low = 3.0, high = 9.0}',
                         "v0_mps = nan", r"impact.v0_mps = nan must be a finite number"),
    "infinite soil Cd": ("config", 'preset = "wf34"', 'preset = "wf34"\nCd = inf',
                         r"soils.sand.Cd = inf must be a finite number"),
    "NaN step": ("config", "[success]", "[solver]\ndt_s = nan\n[success]",
                 r"solver.dt_s = nan"),
    "step above t_max": ("config", "[success]", "[solver]\ndt_s = 1.0\nt_max_s = 0.5\n"
                         "[success]", r"solver.dt_s = 1.0 is not below t_max_s = 0.5"),
    "samples beyond int64": ("config", "samples = 10", "samples = 100000000000000000000000",
                             r"campaign.samples = 100000000000000000000000 must be an integer "
                             r"<= 9223372036854775807"),
    "name not a string": ("config", "samples = 10", "samples = 10\nname = [1]",
                          r"campaign.name = \[1\] must be a string"),
    "effect file not Python": ("config", "[campaign]",
                               '[model]\neffect_files = ["prior.toml"]\n[campaign]',
                               r"model.effect_files: 'prior.toml' is not the path of a Python "
                               r"file"),
    "NUL in an effect file": ("config", "[campaign]",
                              '[model]\neffect_files = ["a\\u0000.py"]\n[campaign]',
                              r"model.effect_files: 'a\\x00.py' is not the path"),
    "prior mean overflows": ("prior", "mean = [0.3, 3.4]", "mean = [1000.0, 3.4]",
                             r"soils.fit.prior: .*prior.toml: mean \[1000.0, 3.4\] is out of "
                             r"range"),
    "prior NaN mean": ("prior", "mean = [0.3, 3.4]", "mean = [nan, 3.4]",
                       r"prior.toml: mean and cov must be finite"),
    "prior bounds inverted": ("prior", "lower = [0.01, 0.1]", "lower = [1000.0, 0.1]",
                              r"prior.toml: each lower must be below its upper"),
    "prior huge integer bound": ("prior", "lower = [0.01, 0.1]", f"lower = [{HUGE}, 0.1]",
                                 r"prior.toml lacks \[soil\] or \[prior\]"),
    "prior [model] not a table": ("prior", "[soil]", "model = 3\n[soil]",
                                  r"prior.toml: \[model\] must be a table"),
    "prior [soil] not a table": ("prior", "[soil]\n", "soil = 1\n[ignored]\n",
                                 r"prior.toml: \[soil\] must be a table"),
}


@pytest.mark.parametrize("case", list(BAD_CONFIGS))
def test_bad_campaign_config_is_a_named_error(tmp_path, case):
    from penrisk.campaign import CampaignConfigError, load_campaign

    which, old, new, message, *head = BAD_CONFIGS[case]
    texts = {"config": CONFIG, "prior": PRIOR}
    assert old in texts[which], old
    texts[which] = (head[0] if head else "") + texts[which].replace(old, new, 1)
    (tmp_path / "prior.toml").write_text(texts["prior"])
    path = tmp_path / "config.toml"
    path.write_text(texts["config"])
    with pytest.raises(CampaignConfigError, match=message) as info:
        load_campaign(path)
    assert str(path) in str(info.value)


def test_base_config_of_the_bad_ones_loads(tmp_path):
    from penrisk.campaign import load_campaign

    (tmp_path / "prior.toml").write_text(PRIOR)
    (tmp_path / "config.toml").write_text(CONFIG)
    assert set(load_campaign(tmp_path / "config.toml").soils) == {"sand", "fit"}
