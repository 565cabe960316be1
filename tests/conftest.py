"""Shared test settings.

``PENRISK_TEST_SIZE`` is the size knob: ``small`` (default, what CI runs) keeps every
heavy check short; ``full`` runs them at full size (finer steps, more samples).
"""

import os

import pytest

SIZE = os.environ.get("PENRISK_TEST_SIZE", "small")
if SIZE not in ("small", "full"):
    raise ValueError(f"PENRISK_TEST_SIZE={SIZE!r}: use 'small' or 'full'")
FULL = SIZE == "full"


def pytest_report_header(config):
    return f"penrisk test size: {SIZE} (PENRISK_TEST_SIZE=small|full)"


# The files that take longest from a cold numba cache, longest first (fits and diagnoses
# over many kernel variants, fine reference steps).  pytest-xdist's loadfile deals files to
# the workers in collection order, so these go first, ranked by a fresh-clone run's
# seconds per file (test_forward 636, test_diagnose 569, test_effects 370 before it moved
# to a fixed step, test_model_loop 304, test_step_control 216, ...): a heavy file dealt
# last made the suite's tail (29:46 on 2 workers with one idle for its last 8 minutes,
# against 21:20 for the same work before the file order changed).  Longest first is within
# 4/3 of the best split (Graham's LPT bound).  Files that share kernel variants are dealt
# apart in time, so that one compiles what the other then loads from the disk cache:
# test_model_loop after test_forward (the same crust), test_effects after test_diagnose
# (the library's single effects).  PENRISK_TEST_TIMES=FILE records each file's seconds,
# and every compile, to re-rank them.
HEAVY_FIRST = ("test_forward.py", "test_diagnose.py", "test_model_loop.py",
               "test_step_control.py", "test_effects.py", "test_cache.py", "test_plotting.py",
               "test_residual_profile.py", "test_bench.py", "test_diagnose_crust.py",
               "test_soil_profile.py", "test_calibrate.py", "test_kernel_physics.py",
               "test_docs.py", "test_droptest_layers.py", "test_campaign_run.py",
               "test_query_report.py", "test_campaign_stats.py", "test_reference_scipy.py",
               "test_layered_campaign.py")


def pytest_collection_modifyitems(session, config, items):
    rank = {name: k for k, name in enumerate(HEAVY_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: file order kept


_FILE_SECONDS: dict[str, float] = {}


def pytest_runtest_logreport(report):
    if os.environ.get("PENRISK_TEST_TIMES"):
        name = report.nodeid.split("::")[0]
        _FILE_SECONDS[name] = _FILE_SECONDS.get(name, 0.0) + report.duration


def pytest_sessionfinish(session, exitstatus):
    path = os.environ.get("PENRISK_TEST_TIMES")
    if path and _FILE_SECONDS:
        with open(f"{path}.{os.getpid()}", "w") as f:
            for name, sec in sorted(_FILE_SECONDS.items(), key=lambda kv: -kv[1]):
                f.write(f"{sec:9.1f} {name}\n")
    if path and _COMPILES:
        with open(f"{path}.{os.getpid()}.compiles", "w") as f:
            f.writelines(_COMPILES)


# With PENRISK_TEST_TIMES set, every top-level numba compile (not a load from the disk
# cache: numba fires no compile event for those) is recorded with its test, function and
# seconds, in FILE.pid.compiles: the suite's time is numba's, and this says whose.
_COMPILES: list[str] = []
_CURRENT_TEST = ["(collection)"]


def pytest_runtest_setup(item):
    _CURRENT_TEST[0] = item.nodeid


if os.environ.get("PENRISK_TEST_TIMES"):
    import time

    from numba.core import event as _event

    class _CompileLog(_event.Listener):
        depth = 0

        def on_start(self, ev):
            self.depth += 1
            if self.depth == 1:
                self.t0 = time.perf_counter()

        def on_end(self, ev):
            self.depth -= 1
            if self.depth == 0:
                fn = ev.data["dispatcher"].py_func
                _COMPILES.append(f"{time.perf_counter() - self.t0:8.1f} {fn.__module__}."
                                 f"{fn.__name__} {_CURRENT_TEST[0]}\n")

    _event.register("numba:compile", _CompileLog())


@pytest.fixture(scope="session")
def full_size():
    return FULL


LANE_TEST_EFFECTS = ("depth_hardening", "nose_ogive", "added_mass")
"""The effect variant of test_kernel_physics' lane test, which test_effects' Mars batch
uses too: a variant is keyed by its effects in their order, so one compile serves both."""

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REFERENCE_CONFIG = os.path.join(ROOT, "campaigns", "mml_mars_reference.toml")


def fresh_python(code, timeout=120):
    """What ``code`` prints when run by a Python interpreter of its own (for what an import
    loads, or a numba setting read at startup); fails the test with its stderr if it fails."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=timeout)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def config_with(text, **values):
    """``text``, a campaign config, with the ``key = value`` line of each key given set to its
    value (a number, or a string, written quoted), its comment kept.  Fails the test unless
    each key has exactly one such line: a shipped config whose line changed would otherwise
    leave a test silently at the shipped size (a chunk size changed once would have)."""
    import re

    for key, value in values.items():
        # (TOML's booleans are not Python's, and a quote inside a string would need escaping)
        assert isinstance(value, (int, float, str)) and not isinstance(value, bool), value
        assert '"' not in str(value) and "\\" not in str(value), value
        new = f'"{value}"' if isinstance(value, str) else repr(value)
        text, n = re.subn(rf"(?m)^({re.escape(key)} = )[^#\n]*?(\s*(#.*)?)$",
                          lambda m: m.group(1) + new + m.group(2), text)
        assert n == 1, f"the config has {n} lines '{key} = ...', not one"
    return text


def small_config(tmp_path, name, samples, extra="", sampler=None):
    """The reference campaign config at ``samples`` samples, in chunks of 1000, written
    under ``tmp_path`` (``extra`` appended, ``sampler`` with 4 replicates), loaded."""
    from penrisk.campaign import load_campaign

    with open(REFERENCE_CONFIG) as f:
        text = f.read()
    text = config_with(text, samples=samples, chunk_size=1000)
    if sampler:  # replicates on the line after, in the [campaign] table
        text = config_with(text, sampler=sampler).replace(
            f'sampler = "{sampler}"', f'sampler = "{sampler}"\nreplicates = 4', 1)
    path = tmp_path / f"{name}.toml"
    path.write_text(text + extra)
    return load_campaign(path)


HAND_PRIOR = """\
[soil]
rho_kgm3 = 1400.0
E_Pa = 15e6
nu = 0.3
mu = 0.39
phi_deg = 32.0
[prior]
params = ["Cd", "Cms"]
space = ["log", "log"]
lower = [0.01, 0.1]
upper = [100.0, 2000.0]
mean = [0.3, 3.4]
cov = [[0.04, 0.01], [0.01, 0.09]]
"""
"""A calibrated prior written by hand (the export format of calibrate --export-prior)."""

