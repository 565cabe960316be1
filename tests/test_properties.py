"""Property-based tests: valid inputs mutated at random give a result or a named error.

The inputs are the shipped drop-test set ``paper-table5``, a set with time series written
by :func:`write_drop_tests`, the shipped campaign configs (``campaigns/*.toml``), a small
config like those of ``test_campaign_run.py`` and one whose soil class samples a
calibrated prior.  Each is mutated (cells deleted, duplicated, swapped or replaced by
random text, NaN, inf, negative or huge numbers, empty strings, unicode; files truncated
mid-line, re-encoded or deleted; columns dropped; TOML keys renamed and values changed to
another type) and read: every outcome must be a result or an :class:`InputError` naming
the file, never another exception, and the CLI must exit 0 or 2 and leave no partly
written file.

``PENRISK_TEST_SIZE=full`` runs several hundred examples per property; ``small`` (the
default, CI) a few dozen.  Examples are derandomized, so a CI run is reproducible.
"""

import csv
import io
import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from conftest import HAND_PRIOR
import tomli_w
import xarray as xr
from hypothesis import HealthCheck, given, reject, settings
from hypothesis import strategies as st

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

import penrisk.cli
from penrisk.campaign import load_campaign
from penrisk.campaign.runner import partial_dir
from penrisk.errors import InputError
from penrisk.measurements import (
    drop_test_impacts,
    read_drop_tests,
    read_soils,
    shipped_drop_tests_path,
    write_drop_tests,
)

from conftest import FULL, config_with

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = 400 if FULL else 50
CLI_EXAMPLES = 60 if FULL else 12


def _settings(n):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much,
                                           HealthCheck.function_scoped_fixture])


# --------------------------------------------------------------------------- base inputs

def _files_of(path: Path) -> dict[str, str]:
    return {str(p.relative_to(path)): p.read_text(encoding="utf-8")
            for p in sorted(path.rglob("*.csv"))}


def _series_set() -> dict[str, str]:
    """A small campaign with accelerometer series (pre-impact samples included)."""
    t = np.round(np.arange(-0.001, 0.04, 2e-4), 10)
    pulse = np.where(t > 0, 25.0 * np.sin(np.pi * np.clip(t, 0, 0.03) / 0.03), 0.0)
    table = {
        "tests": [
            {"test_id": "S01", "soil": "sand", "v0_mps": 9.6, "m_prim_kg": 33.2,
             "m_payload_kg": 22.2, "f_lim_N": 6240.0, "stones": "none", "depth_m": 0.6,
             "depth_m_sigma": 0.02, "payload_peak_g": 25.0, "notes": "first, with series"},
            {"test_id": "S02", "soil": "sand", "v0_mps": 6.2, "m_prim_kg": 33.2,
             "m_payload_kg": 22.2, "f_lim_N": "none", "stones": "radius_single",
             "stone_diameter_m": 0.1, "depth_m": 0.5, "crush_mm": 3.0},
            {"test_id": "S03", "soil": "clay", "v0_mps": 4.3, "m_prim_kg": 30.0,
             "m_payload_kg": 20.0, "f_lim_N": 3310.0},
        ],
        "soils": [
            {"soil": "sand", "rho_kgm3": 1400.0, "E_Pa": 15e6, "nu": 0.3, "mu": 0.39,
             "phi_deg": 32.0, "S_number": 6.0, "Cd": 1.4, "Cms": 30.0},
            {"soil": "clay", "rho_kgm3": 1700.0, "E_Pa": 5e6, "nu": 0.45, "mu": 0.2,
             "K0": 0.7, "cohesion_Pa": 2e4, "Cd": 0.5, "Cms": 60.0, "notes": "stiff"},
        ],
        "series": {"S01": {"t_s": t, "payload_g": pulse, "nose_g": 1.1 * pulse,
                           "depth_m": np.clip(t, 0, None) * 9.0},
                   "S02": {"t_s": t[::3], "payload_g": pulse[::3]}},
    }
    with tempfile.TemporaryDirectory() as tmp:
        return _files_of(write_drop_tests(table, Path(tmp) / "syn"))


DROP_SETS = {"paper-table5": _files_of(shipped_drop_tests_path("paper-table5")),
             "series": _series_set()}

PRIOR = HAND_PRIOR + 'source = "hand-written for the property tests"\n'

SMALL = """\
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
Cms = {dist = "lognormal", median = 20.0, sigma = 0.2}
[terrains.lab]
soils = "sand"
"""

WITH_MODEL = """\
[campaign]
samples = 10
seed = 1
sampler = "lhs"
[probe]
preset = "lab"
limiter = "none"
[impact]
v0_mps = 8.0
[solver]
depth_tol_m = 1e-5
[success]
depth_min_m = 0.2
depth_max_m = 0.8
payload_max_g = 30.0
no_bottoming = false
[model]
effects = ["depth_hardening"]
"depth_hardening.h" = {dist = "uniform", low = 0.5, high = 2.0}
[soils.fit]
prior = "prior.toml"
[soils.loose]
preset = "wf34"
"depth_hardening.h" = 1.5
[terrains.lab]
soils = {fit = 0.5, loose = 0.5}
rock_abundance = 0.1
[design]
"probe.m_payload_kg" = [20.0, 22.2]
"""


def _small_run_config():
    """The reference campaign as test_campaign_run.py shrinks it."""
    text = (ROOT / "campaigns" / "mml_mars_reference.toml").read_text()
    return config_with(text, samples=96, chunk_size=48)


CONFIGS = {p.stem: {"config.toml": p.read_text()} for p in sorted((ROOT / "campaigns").glob("*.toml"))}
CONFIGS["run_small"] = {"config.toml": _small_run_config()}
CONFIGS["small"] = {"config.toml": SMALL}
CONFIGS["with_model"] = {"config.toml": WITH_MODEL, "prior.toml": PRIOR}


def test_base_inputs_are_valid(tmp_path):
    for name, files in DROP_SETS.items():
        read_drop_tests(_write(tmp_path / name, files))
    for name, files in CONFIGS.items():
        load_campaign(_write(tmp_path / name, files) / "config.toml")


# --------------------------------------------------------------------------- mutations

TEXT = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)
NASTY = ["", " ", "nan", "NaN", "-nan", "inf", "-inf", "Infinity", "-1", "-0", "0", "1e308",
         "1e309", "-1e308", "1e-320", "none", "None", "true", "0x1A", "1,5", "9,6", "1_000",
         "∞", "é", "\u00a0", "\ufeff", "\x00", '"', "'", "\n", "\r", "\r\n", ";", "\t", ",",
         "../x", "/", "S01", "T01", "wf34", "sand", "t_s", "test_id", "soil", "notes",
         "depth_m", "radius_single", "x" * 200, "1" * 400, "𝟗", "١٢", "1e-3", "0.5"]
CELL = st.one_of(st.sampled_from(NASTY), TEXT,
                 st.floats(allow_nan=True, allow_infinity=True).map(repr),
                 st.integers(-10**30, 10**30).map(str))


def _pick(data, choices, label):
    """A uniform choice: hypothesis's own draws lean towards the first (simplest) item."""
    choices = list(choices)
    return choices[data.draw(st.integers(0, 2**16 - 1), label=label) % len(choices)]


def _index(data, n, label):
    return _pick(data, range(max(n, 1)), label)


def _parse(text):
    try:
        return list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error:
        return None


def _unparse(rows):
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(rows)
    return out.getvalue()


def _mutate_csv(data, text: str) -> str | bytes:
    """One random change of a CSV file's text (structure-aware or raw)."""
    op = _pick(data,
        ["replace", "replace", "replace", "delete_cell", "duplicate_cell", "swap_cells",
         "swap_rows_cell", "drop_column", "rename_column", "delete_row", "duplicate_row",
         "append_row", "truncate", "delimiter", "insert_text", "encoding", "empty",
         "blank_lines", "decimal_comma"], "csv op")
    rows = _parse(text)
    if op in ("truncate", "delimiter", "insert_text", "encoding", "empty", "blank_lines",
              "decimal_comma") or not rows:
        if op == "truncate":
            return text[:_index(data, len(text), "cut at")]
        if op == "delimiter":
            return text.replace(",", data.draw(st.sampled_from([";", "\t", " "])))
        if op == "insert_text":
            at = _index(data, len(text) + 1, "at")
            return text[:at] + data.draw(CELL, label="inserted") + text[at:]
        if op == "encoding":
            enc = data.draw(st.sampled_from(["utf-16", "latin-1", "cp1252", "garbage"]))
            if enc == "garbage":
                return data.draw(st.binary(max_size=64), label="bytes")
            return (text + "é,ü\n").encode(enc, errors="replace")
        if op == "blank_lines":
            return text.replace("\n", "\n\n,,,\n")
        if op == "decimal_comma":  # a European spreadsheet: ';' between cells, ',' decimals
            return text.replace(",", ";").replace(".", ",")
        return ""
    i = _index(data, len(rows), "row")
    row = rows[i]
    j = _index(data, len(row), "column")
    if op == "replace" and row:
        row[j] = data.draw(CELL, label="value")
    elif op == "rename_column" and rows[0]:
        rows[0][min(j, len(rows[0]) - 1)] = data.draw(CELL, label="name")
    elif op == "delete_cell" and row:
        del row[j]
    elif op == "duplicate_cell" and row:
        row.insert(j, row[j])
    elif op == "swap_cells" and row:
        k = _index(data, len(row), "other column")
        row[j], row[k] = row[k], row[j]
    elif op == "swap_rows_cell":
        k = _index(data, len(rows), "other row")
        if j < len(row) and j < len(rows[k]):
            row[j], rows[k][j] = rows[k][j], row[j]
    elif op == "drop_column":
        for r in rows:
            if j < len(r):
                del r[j]
    elif op == "delete_row":
        del rows[i]
    elif op == "duplicate_row":
        rows.insert(i, list(row))
    elif op == "append_row":
        rows.append([data.draw(CELL, label="cell") for _ in rows[0]])
    return _unparse(rows)


def _mutate_set(data, files: dict) -> dict:
    files = dict(files)
    for _ in range(data.draw(st.integers(1, 3), label="mutations")):
        op = _pick(data, ["edit"] * 6 + ["delete_file", "stray_file", "rename_series",
                                         "copy_series", "retime"], "set op")
        names = sorted(files)
        series = [n for n in names if n.startswith("series/")]
        if op in ("rename_series", "copy_series", "retime") and not series:
            op = "edit"
        if not names:
            op = "stray_file"
        if op == "edit":
            name = _pick(data, names, "file")
            text = files[name]
            if isinstance(text, bytes):
                text = text.decode("utf-8", errors="replace")
            files[name] = _mutate_csv(data, text)
        elif op == "delete_file":
            del files[_pick(data, names, "deleted")]
        elif op == "retime":  # a series in ms, or not starting at the impact
            name = _pick(data, series, "series file")
            files[name] = _retime(files[name], data.draw(st.sampled_from([1e3, 1e-3, -1.0, 1.0])),
                                  data.draw(st.sampled_from([0.0, 1e-4, -1e-3, 0.5, -5.0, 3.0])))
        elif op == "stray_file":
            stray = data.draw(st.sampled_from(["series/notes.txt", "series/UNKNOWN.csv",
                                               "series/.hidden.csv", "series/sub/x.csv",
                                               "README.md", "series"]))
            if stray == "series" or "series" in files:  # series/ a file, not a directory
                files = {k: v for k, v in files.items() if not k.startswith("series/")}
                stray = "series"
            files[stray] = "t_s\n0.0\n"
        else:
            src = _pick(data, series, "series file")
            new = "series/" + data.draw(st.sampled_from(["T01", "T00", "S03", "T99", "s01",
                                                         " S01", "S01 "]), label="as") + ".csv"
            files[new] = files[src]
            if op == "rename_series":
                del files[src]
    return files


def _retime(text, scale, offset):
    """``text`` (a series CSV) with ``t_s -> scale * t_s + offset``, where it parses."""
    rows = _parse(text if isinstance(text, str) else "")
    if not rows or "t_s" not in rows[0]:
        return text
    j = rows[0].index("t_s")
    for r in rows[1:]:
        try:
            r[j] = repr(scale * float(r[j]) + offset)
        except (ValueError, IndexError):
            pass
    return _unparse(rows)


def _write(path: Path, files: dict) -> Path:
    path.mkdir(parents=True)
    for name, text in files.items():
        p = path / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, bytes):
            p.write_bytes(text)
        else:
            p.write_text(text, encoding="utf-8", newline="")
    return path


def _named(fn, *args, where: str | None = None):
    """``fn(*args)``, or None where it raised an InputError (naming ``where``)."""
    try:
        return fn(*args)
    except InputError as exc:
        msg = str(exc)
        assert msg.strip(), f"{type(exc).__name__} without a message"
        if where is not None:
            for p in getattr(exc, "problems", [msg]):
                assert where in p, f"problem does not name {where}: {p}"
        return None


def _assert_same_dataset(a: xr.Dataset, b: xr.Dataset):
    assert set(a.data_vars) == set(b.data_vars)
    for name in a.data_vars:
        x, y = a[name].values, b[name].values
        if x.dtype.kind == "f":
            np.testing.assert_array_equal(x, y, err_msg=name)
        else:
            assert x.tolist() == y.tolist(), name
    assert a["test_id"].values.tolist() == b["test_id"].values.tolist()


# --------------------------------------------------------------------------- drop tests

@_settings(EXAMPLES)
@given(data=st.data(), base=st.sampled_from(sorted(DROP_SETS)))
def test_mutated_drop_test_set_reads_or_names_the_problem(data, base):
    files = _mutate_set(data, DROP_SETS[base])
    with tempfile.TemporaryDirectory() as tmp:
        path = _write(Path(tmp) / "camp", files)
        ds = _named(read_drop_tests, path, where=str(path))
        soils = _named(read_soils, path, where=str(path / "soils.csv"))
        if (path / "soils.csv").exists():
            _named(read_soils, path / "soils.csv", where=str(path / "soils.csv"))
        if ds is None:
            return
        assert soils is not None  # a set that reads has readable soils
        _named(drop_test_impacts, ds)
        # A set that reads is a set that writes: read -> write -> read gives the same.
        again = read_drop_tests(write_drop_tests(ds, Path(tmp) / "copy"))
        _assert_same_dataset(ds, again)


def _table_of(files: dict) -> dict | None:
    """A write_drop_tests table from a set's (mutated) tests.csv and soils.csv texts."""
    table = {}
    for key, name in (("tests", "tests.csv"), ("soils", "soils.csv")):
        text = files.get(name)
        if not isinstance(text, str):
            return None
        try:
            rows = list(csv.DictReader(io.StringIO(text, newline="")))
        except csv.Error:
            return None
        table[key] = [{k: v for k, v in r.items() if isinstance(k, str) and k}
                      for r in rows]
    return table


@_settings(EXAMPLES)
@given(data=st.data(), base=st.sampled_from(sorted(DROP_SETS)))
def test_overwrite_replaces_a_valid_set_or_leaves_it_whole(data, base):
    """Overwriting a valid set with a mutated table either replaces it or leaves it whole."""
    table = _table_of(_mutate_set(data, DROP_SETS[base]))
    if table is None:
        reject()
    with tempfile.TemporaryDirectory() as tmp:
        old = _write(Path(tmp) / "camp", DROP_SETS[base])
        before = {p: p.read_bytes() for p in old.rglob("*") if p.is_file()}
        try:
            write_drop_tests(table, old, overwrite=True)
        except InputError as exc:
            assert ".tmp" not in str(exc), str(exc)
            assert {p: p.read_bytes() for p in old.rglob("*") if p.is_file()} == before
        else:
            read_drop_tests(old)
            assert not list(old.glob("series/*.csv"))  # the table had no series
        assert sorted(p.name for p in Path(tmp).iterdir()) == ["camp"]


# --------------------------------------------------------------------------- campaigns

TOML_SCALAR = st.one_of(
    st.booleans(), st.integers(-2**63, 2**63 - 1), st.integers(-10**400, 10**400),
    st.floats(allow_nan=True, allow_infinity=True), TEXT,
    st.sampled_from([0, -1, -1.0, 0.0, 1e308, -1e308, 1e-320, 1e-300, "", "none", "nan",
                     "random", "lhs", "sobol", "mml", "lab", "wf34", "mars-dem", "uniform",
                     "lognormal", "truncnormal", "fixed", "depth_hardening", "prior.toml",
                     "config.toml", ".", "..", "/", "\x00"]),
    st.datetimes(), st.dates(), st.times())
TOML_VALUE = st.recursive(TOML_SCALAR, lambda c: st.lists(c, max_size=3)
                          | st.dictionaries(TEXT, c, max_size=3), max_leaves=6)


def _slots(obj, prefix=()):
    """Every (container, key) of a parsed TOML document, depth first."""
    items = obj.items() if isinstance(obj, dict) else enumerate(obj)
    for k, v in list(items):
        yield obj, k
        if isinstance(v, (dict, list)) and v:
            yield from _slots(v, prefix + (k,))


def _mutate_toml_data(data, doc: dict, skip=()) -> dict:
    slots = [(c, k) for c, k in _slots(doc) if not (c is doc and k in skip)
             and not any(c is doc.get(s) for s in skip)]
    if not slots:
        return doc
    container, key = _pick(data, slots, "slot")
    op = _pick(data, ["number", "replace", "replace", "delete", "rename", "wrap", "swap",
                      "copy"], "toml op")
    value = container[key]
    if op == "delete":
        del container[key]
    elif op == "rename" and isinstance(container, dict):
        new = data.draw(st.one_of(TEXT, st.sampled_from(
            [str(key) + "x", str(key)[:-1], str(key).upper(), "samples", "preset", "dist",
             "soils", "low", "high", "value", "Cms", "limiter"])), label="new key")
        container[new] = container.pop(key)
    elif op == "number" and isinstance(value, (int, float)) and not isinstance(value, bool):
        container[key] = data.draw(st.sampled_from(
            [-value, 0, value * 1e300, float("nan"), float("inf"), -math.inf, float(value),
             int(value) if math.isfinite(value) else 0, str(value), value * 10**400
             if isinstance(value, int) else value * 1e-300]), label="number")
    elif op == "wrap":
        container[key] = data.draw(st.sampled_from(
            [[value], {"value": value}, {"dist": value}, str(value), True]), label="wrapped")
    elif op in ("swap", "copy"):
        others = list(container) if isinstance(container, dict) else list(range(len(container)))
        other = _pick(data, others, "other")
        if op == "swap":
            container[key], container[other] = container[other], value
        else:
            container[other] = value
    else:
        container[key] = data.draw(TOML_VALUE, label="value")
    return doc


def _mutate_toml(data, text: str, skip=()) -> str:
    op = _pick(data, ["data"] * 12 + ["truncate", "delete_line", "duplicate_line",
                                      "junk_line"], "toml text op")
    if op != "data":
        lines = text.splitlines(keepends=True)
        if op == "truncate":
            return text[:_index(data, len(text), "cut at")]
        i = _index(data, len(lines), "line")
        if skip and lines and lines[i].strip().startswith(tuple(f"[{s}" for s in skip)):
            return text
        if op == "delete_line" and lines:
            del lines[i]
        elif op == "duplicate_line" and lines:
            lines.insert(i, lines[i])
        else:
            lines.insert(i, data.draw(TEXT, label="junk") + "\n")
        return "".join(lines)
    doc = _mutate_toml_data(data, tomllib.loads(text), skip)
    try:
        return tomli_w.dumps(doc)
    except (TypeError, ValueError):
        reject()


def _mutate_config(data, files: dict, skip=(), most=3) -> dict:
    files = dict(files)
    for _ in range(data.draw(st.integers(1, most), label="mutations")):
        name = _pick(data, sorted(files), "file")
        if data.draw(st.integers(0, 19), label="delete?") == 19:
            del files[name]
            if not files:
                break
            continue
        text = files[name]
        try:
            files[name] = _mutate_toml(data, text, skip)
        except tomllib.TOMLDecodeError:  # a text mutation before broke it: break it more
            files[name] = text[:len(text) // 2]
    return files


def _load_named(path: Path):
    try:
        return load_campaign(path)
    except InputError as exc:
        assert str(path) in str(exc), f"error does not name {path}: {exc}"
        return None


@_settings(EXAMPLES)
@given(data=st.data(), base=st.sampled_from(sorted(CONFIGS)))
def test_mutated_campaign_config_loads_or_names_the_problem(data, base):
    files = _mutate_config(data, CONFIGS[base])
    with tempfile.TemporaryDirectory() as tmp:
        path = _write(Path(tmp) / "cfg", files) / "config.toml"
        cfg = _load_named(path)
        if cfg is None:
            return
        # What loads is usable: every fixed input a finite number, a valid step, a hash.
        dists = dict(cfg.inputs)
        dists.update({f"model.{k}": d for k, d in cfg.model_dists.items()})
        for sc in cfg.soils.values():
            dists.update({f"soils.{sc.name}.{k}": d for k, d in sc.dists.items()})
            dists.update({f"soils.{sc.name}.{k}": d for k, d in sc.effect_dists.items()})
            if sc.prior_mean is not None:
                assert np.all(np.isfinite(sc.prior_mean)) and np.all(np.isfinite(sc.prior_chol))
            sc.base.validate()
        for name, d in dists.items():
            assert all(math.isfinite(v) for v in d.params.values()), (name, d.params)
        assert all(math.isfinite(v) for v in cfg.model.values.values())
        cfg.solver.validate()
        cfg.probe.validate()
        assert all(isinstance(x, str) for x in [cfg.name, cfg.description]
                   + [t.description for t in cfg.terrains.values()])
        assert len(cfg.hash) == 64 and len(cfg.designs) >= 1
        assert math.isclose(sum(w for t in cfg.terrains.values()
                                for w in t.soil_weights.values()), len(cfg.terrains))


# --------------------------------------------------------------------------- the CLI

def _cli(argv, capsys):
    rc = penrisk.cli.main(argv)
    out = capsys.readouterr()
    assert rc in (0, 2), (rc, out.err)
    if rc == 2:
        assert out.err.startswith(f"penrisk {argv[0]}: error: ") and "Traceback" not in out.err
    return rc


@_settings(CLI_EXAMPLES)
@given(data=st.data(), base=st.sampled_from(sorted(DROP_SETS)))
def test_cli_compare_exits_0_or_2_and_writes_whole_files(data, base, capsys):
    files = _mutate_set(data, DROP_SETS[base])
    with tempfile.TemporaryDirectory() as tmp:
        path = _write(Path(tmp) / "camp", files)
        out = Path(tmp) / "out.json"
        rc = _cli(["compare", str(path), "--json", str(out), "--dt", "5e-5"], capsys)
        left = sorted(p.name for p in Path(tmp).iterdir())
        if rc == 0:
            assert left == ["camp", "out.json"]
            json.loads(out.read_text())
        else:
            assert left == ["camp"]


RUN_CONFIGS = ("lab_drop_tests", "small")


@_settings(CLI_EXAMPLES)
@given(data=st.data(), base=st.sampled_from(RUN_CONFIGS))
def test_cli_run_exits_0_or_2_and_leaves_no_partial_result(data, base, capsys):
    # [solver] is kept: a mutated step of 1e-300 s is valid input that never finishes.
    files = _mutate_config(data, CONFIGS[base], skip=("solver",), most=1)
    with tempfile.TemporaryDirectory() as tmp:
        path = _write(Path(tmp) / "cfg", files) / "config.toml"
        out = Path(tmp) / "out.nc"
        rc = _cli(["run", str(path), "-o", str(out), "--samples", "8", "--chunk-size", "4",
                   "--quiet"], capsys)
        assert not partial_dir(out).exists()
        left = sorted(p.name for p in Path(tmp).iterdir())
        if rc == 0:
            assert left == ["cfg", "out.nc"]
            with xr.open_dataset(out, engine="h5netcdf") as ds:
                assert ds.sizes["sample"] == 8
        else:
            assert left == ["cfg"]


@pytest.mark.parametrize("base", sorted(DROP_SETS))
def test_cli_compare_of_an_unmutated_set_exits_0(tmp_path, base, capsys):
    path = _write(tmp_path / "camp", DROP_SETS[base])
    out = tmp_path / "out.json"
    assert _cli(["compare", str(path), "--json", str(out), "--dt", "5e-5"], capsys) == 0
    assert json.loads(out.read_text())


@pytest.mark.parametrize("base", RUN_CONFIGS)
def test_cli_run_of_an_unmutated_config_exits_0(tmp_path, base, capsys):
    path = _write(tmp_path / "cfg", CONFIGS[base]) / "config.toml"
    out = tmp_path / "out.nc"
    assert _cli(["run", str(path), "-o", str(out), "--samples", "8", "--chunk-size", "4",
                 "--quiet"], capsys) == 0
    assert not partial_dir(out).exists()
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds.sizes["sample"] == 8
