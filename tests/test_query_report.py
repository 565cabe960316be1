"""``query``, ``report`` and the depth-distributions notebook, on small campaign results:
every number checked against a plain numpy computation on the dataset."""

import json
from pathlib import Path

import numpy as np
import pytest

import penrisk.cli
from cf_check import cf_problems
from conftest import small_config
from penrisk.campaign import run_campaign
from penrisk.campaign.query import (
    QueryError,
    ResultError,
    format_query,
    open_result,
    query,
    summarize_text,
)
from penrisk.campaign.stats import wilson
from penrisk.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
MODES = ("none", "too_shallow", "too_deep", "over_g", "bottomed", "rock_hit", "numerical",
         "too_shallow_on_ice", "tilted", "ricochet")  # appended, never renumbered
F_LIM = [15000.0, 24500.0]


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """The reference campaign, 3000 random samples (750 per terrain)."""
    tmp = tmp_path_factory.mktemp("query")
    cfg = small_config(tmp, "mml_small", 3000)
    return run_campaign(cfg, tmp / "mml_small.nc", progress=False)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A design sweep over the limiter force, scrambled Sobol with 4 replicates."""
    tmp = tmp_path_factory.mktemp("sweep")
    extra = f'\n[design]\n"limiter.f_lim_N" = {F_LIM}\n'
    cfg = small_config(tmp, "mml_sweep", 2000, extra=extra, sampler="sobol")
    return run_campaign(cfg, tmp / "mml_sweep.nc", progress=False)


@pytest.fixture(scope="module")
def ds(result):
    d = open_result(result)
    yield d
    d.close()


def _terrains(ds):
    return ds["terrain"].attrs["flag_meanings"].split()


# ------------------------------------------------------------------------------ query

def test_query_numbers_equal_numpy(ds):
    names = _terrains(ds)
    answer = query(ds)
    assert [c["terrain"] for c in answer["cells"]] == names
    assert answer["samples"] == ds.sizes["sample"] == 3000
    assert answer["confidence_interval"] == ds.attrs["confidence_interval"]
    assert "best_design" not in answer  # one design only
    crit = answer["success_criteria"]
    terr = json.loads(ds.attrs["terrains"])
    for t, cell in enumerate(answer["cells"]):
        m = ds["terrain"].values == t
        n = int(m.sum())
        succ = ds["success"].values[m].astype(bool)
        depth = ds["depth_m"].values[m]
        g = ds["payload_peak_g"].values[m]
        fm = ds["failure_mode"].values[m]
        assert cell["n"] == n == 500
        assert cell["success"]["n"] == succ.sum()
        assert cell["success"]["p"] == pytest.approx(succ.mean(), abs=1e-15)
        dv = depth[np.isfinite(depth)]
        assert cell["depth_m"]["n_valid"] == dv.size
        assert cell["depth_m"]["min"] == pytest.approx(dv.min())
        assert cell["depth_m"]["max"] == pytest.approx(dv.max())
        for p in (1, 5, 50, 95, 99):
            assert cell["depth_m"][f"p{p}"] == pytest.approx(np.nanpercentile(depth, p))
        gv = g[np.isfinite(g)]
        assert cell["payload_peak_g"]["mean"] == pytest.approx(gv.mean())
        assert cell["payload_peak_g"]["p99"] == pytest.approx(np.percentile(gv, 99))
        assert cell["payload_peak_g"]["max"] == pytest.approx(gv.max())
        assert cell["crush_mm"]["p95"] == pytest.approx(np.nanpercentile(ds["crush_mm"].values[m], 95))
        # the same answer in xarray, on terrain x design, with its units
        qd = answer.to_dataset()
        at = {"terrain": names[t], "design": 0}
        assert float(qd["p_success"].sel(at)) == cell["success"]["p"]
        assert float(qd["depth_m_p99"].sel(at)) == cell["depth_m"]["p99"]
        assert qd["depth_m_p99"].attrs["units"] == "m" and int(qd["n"].sel(at)) == n
        assert cf_problems(qd) == []
        # failure modes: one count per code, and with the successes they are every sample
        counts = np.bincount(fm, minlength=len(MODES))
        assert {k: v["n"] for k, v in cell["failure_modes"].items()} == \
            {k: int(counts[i]) for i, k in enumerate(MODES) if k != "none"}
        assert cell["success"]["n"] + sum(v["n"] for v in cell["failure_modes"].values()) == n
        assert counts[0] == succ.sum()
        # marginal conditions
        cond = cell["conditions"]
        assert cond["too_shallow"]["n"] == np.sum(depth < crit["depth_min_m"])
        assert cond["too_deep"]["n"] == np.sum(depth > crit["depth_max_m"])
        assert cond["over_g"]["n"] == np.sum(g > crit["payload_max_g"])
        assert cond["bottomed"]["n"] == ds["bottomed"].values[m].sum()
        assert cond["rock_hit"]["n"] == ds["rock_hit"].values[m].sum()
        assert cond["numerical"]["n"] == np.sum(ds["timed_out"].values[m] | ds["diverged"].values[m])
        assert cell["rocks"]["hit_frequency"] == pytest.approx(ds["rock_hit"].values[m].mean())
        # terrain metadata from the attributes
        assert cell["rock_abundance"] == terr[names[t]]["rock_abundance"]
        assert cell["soil_mix"] == terr[names[t]]["soils"]
        assert sum(cell["soil_mix_sampled"].values()) == pytest.approx(1.0)
    # the campaign's terrains do differ: rocks make failures by rock_hit
    assert answer["cells"][0]["failure_modes"]["rock_hit"]["n"] == 0
    assert answer["cells"][-1]["failure_modes"]["rock_hit"]["n"] > 0


def test_probabilities_sum_to_one_and_intervals_hold_p(ds):
    for cell in query(ds)["cells"]:
        total = cell["success"]["p"] + sum(v["p"] for v in cell["failure_modes"].values())
        assert total == pytest.approx(1.0, abs=1e-12)
        for p in [cell["success"], *cell["failure_modes"].values(), *cell["conditions"].values()]:
            assert 0.0 <= p["low"] <= p["p"] <= p["high"] <= 1.0
            lo, hi = wilson(p["n"], cell["n"])
            assert p["low"] == pytest.approx(lo, abs=1e-12)
            assert p["high"] == pytest.approx(hi, abs=1e-12)
        # the marginal conditions are not exclusive: they can sum past the failures
        assert sum(v["n"] for v in cell["conditions"].values()) >= cell["n"] - cell["success"]["n"]


def test_clopper_pearson_is_wider(ds):
    w = query(ds, terrain="viking_like")["cells"][0]["success"]
    cp_answer = query(ds, terrain="viking_like", method="clopper-pearson")
    cp = cp_answer["cells"][0]["success"]
    assert "Clopper-Pearson" in cp_answer["confidence_interval"]
    assert cp["p"] == w["p"] and cp["low"] <= w["low"] and cp["high"] >= w["high"]


def test_one_terrain_and_text(ds, result):
    answer = query(result, terrain="viking_like")  # from the path, too
    assert [c["terrain"] for c in answer["cells"]] == ["viking_like"]
    text = format_query(answer)
    assert "viking_like" in text and "P(success)" in text and "rock_hit" in text
    assert "typical_plains" not in text
    table = summarize_text(ds)
    for name in _terrains(ds):
        assert name in table
    assert len(table.splitlines()) == 4 + len(_terrains(ds))


def test_unknown_terrain_and_design(ds):
    with pytest.raises(QueryError) as info:
        query(ds, terrain="viking")
    msg = str(info.value)
    assert "did you mean 'viking_like'" in msg
    for name in _terrains(ds):
        assert name in msg
    with pytest.raises(InputError, match=r"design 1 is out of range.*1 design"):
        query(ds, design=1)


def test_open_result_errors(tmp_path):
    with pytest.raises(ResultError, match="does not exist"):
        open_result(tmp_path / "nope.nc")
    (tmp_path / "text.nc").write_text("not netCDF\n")
    with pytest.raises(ResultError, match="not a readable netCDF"):
        open_result(tmp_path / "text.nc")
    import xarray as xr
    xr.Dataset({"depth_m": ("sample", np.zeros(3))}).to_netcdf(tmp_path / "other.nc",
                                                               engine="h5netcdf")
    with pytest.raises(ResultError, match="not a penrisk campaign result"):
        open_result(tmp_path / "other.nc")


# ------------------------------------------------------------------------------ designs

def test_design_sweep(sweep):
    with open_result(sweep) as d:
        answer = query(d)
        names = _terrains(d)
        design = d["design"].values
        terrain = d["terrain"].values
        success = d["success"].values.astype(bool)
        replicate = d["replicate"].values
    assert answer["designs"] == [{"limiter.f_lim_N": f} for f in F_LIM]
    assert len(answer["cells"]) == len(names) * len(F_LIM)
    assert answer["sampler"] == "sobol" and "replicates" in answer["confidence_interval"]
    for cell in answer["cells"]:
        m = (terrain == names.index(cell["terrain"])) & (design == cell["design"])
        assert cell["n"] == m.sum()
        assert cell["design_values"] == {"limiter.f_lim_N": F_LIM[cell["design"]]}
        # Sobol: the estimate is the mean over the replicates' own estimates
        reps = np.unique(replicate[m])
        assert len(reps) == 4
        means = [success[m & (replicate == r)].mean() for r in reps]
        assert cell["success"]["p"] == pytest.approx(np.mean(means))
        total = cell["success"]["p"] + sum(v["p"] for v in cell["failure_modes"].values())
        assert total == pytest.approx(1.0, abs=1e-12)
    best = answer["best_design"]
    assert set(best) == set(names)
    for t, b in best.items():
        ps = [c["success"]["p"] for c in answer["cells"] if c["terrain"] == t]
        assert b["success"]["p"] == max(ps) and ps[b["design"]] == max(ps)
    assert "best design per terrain" in format_query(answer)
    assert "design" in summarize_text(sweep)

    one = query(sweep, terrain="rock_strewn", design=1)
    assert [(c["terrain"], c["design"]) for c in one["cells"]] == [("rock_strewn", 1)]
    assert "best_design" not in one
    with pytest.raises(QueryError) as info:
        query(sweep, design=2)
    assert "limiter.f_lim_N = 15000" in str(info.value) and "24500" in str(info.value)


# ------------------------------------------------------------------------------ CLI

def test_cli_query(result, sweep, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(penrisk.cli, "COMMANDS", {"query": "penrisk.cli.query"})
    out = tmp_path / "q.json"
    assert penrisk.cli.main(["query", str(result), "--terrain", "typical_plains",
                             "--json", str(out)]) == 0
    assert "typical_plains" in capsys.readouterr().out
    written = json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(c))
    assert written["cells"][0]["terrain"] == "typical_plains"
    assert written["cells"][0]["n"] == 500
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q.json"]  # no temp files

    assert penrisk.cli.main(["query", str(result)]) == 0
    text = capsys.readouterr().out
    assert all(t in text for t in ("rock_free_plains", "typical_plains", "viking_like", "rock_strewn"))

    assert penrisk.cli.main(["query", str(sweep), "--design", "1", "--json", str(out)]) == 0
    written = json.loads(out.read_text())
    assert {c["design"] for c in written["cells"]} == {1}
    assert written["cells"][0]["design_values"] == {"limiter.f_lim_N": 24500.0}

    assert penrisk.cli.main(["query", str(result), "--terrain", "rock_strewm"]) == 2
    assert "did you mean 'rock_strewn'" in capsys.readouterr().err
    assert penrisk.cli.main(["query", str(tmp_path / "missing.nc")]) == 2
    assert "does not exist" in capsys.readouterr().err


# ------------------------------------------------------------------------------ report

PNG = b"\x89PNG\r\n\x1a\n"
FIGURES = ["depth_distributions.png", "failure_modes.png", "peak_g_vs_depth.png",
           "success_convergence.png", "success_vs_rock_abundance.png"]
# the reference campaign's layered terrains add these (penrisk.plotting.campaign.LAYERED_FIGURES)
FIGURES += ["success_vs_ice_table_depth.png", "success_vs_layer1_thickness.png"]


def test_report(result, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(penrisk.cli, "COMMANDS", {"report": "penrisk.cli.report"})
    out = tmp_path / "report"
    assert penrisk.cli.main(["report", str(result), "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(FIGURES + ["index.md", "summary.json"])
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == PNG
        assert (out / name).stat().st_size > 10_000
    summary = json.loads((out / "summary.json").read_text())
    assert [c["terrain"] for c in summary["cells"]] == \
        ["rock_free_plains", "typical_plains", "viking_like", "rock_strewn", "insight_like",
         "phoenix_like"]
    index = (out / "index.md").read_text()
    for name in FIGURES + ["summary.json"]:
        assert f"]({name})" in index

    missing_parent = tmp_path / "no" / "report"
    assert penrisk.cli.main(["report", str(result), "-o", str(missing_parent)]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not (tmp_path / "no").exists()


def test_report_design_sweep(sweep, tmp_path):
    from penrisk.plotting.campaign import write_report
    written = write_report(sweep, tmp_path / "r")
    assert sorted(written) == sorted(FIGURES + ["index.md", "summary.json"])
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert len(summary["cells"]) == 12 and "best_design" in summary


# ------------------------------------------------------------------------------ notebook

def test_notebook_executes(tmp_path):
    """The notebook as committed runs top to bottom, in a copy of notebooks/: its campaign
    and its results/ go there, nothing into the tree."""
    import shutil
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    work = tmp_path / "notebooks"
    work.mkdir()
    shutil.copy(ROOT / "notebooks" / "depth_distributions.ipynb", work)
    nb = nbformat.read(work / "depth_distributions.ipynb", as_version=4)
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(work)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    assert "mml_mars_reference.nc" in text and "viking_like" in text
    assert "P(success)" in text
    assert any("image/png" in o.get("data", {}) for o in outputs)  # the inline figure
    assert sorted(p.name for p in (work / "results").iterdir()) == ["mml_mars_reference.nc"]


def test_querying_a_result_loads_no_scipy_stats():
    """``penrisk query`` and ``report`` read a result: importing the campaign package for
    them must not load scipy.stats (0.75 s of a 2.6 s query), which only a Sobol or LHS
    design, or an exact interval, needs; nor must sampling a truncated normal.  Nor
    scipy.integrate (0.3 s), which the rock hits' expected count once took its quadrature
    from, at import and for every terrain with rocks."""
    from conftest import fresh_python
    code = ("import sys\n"
            "import penrisk.cli, penrisk.campaign, penrisk.campaign.query\n"
            "import penrisk.campaign.config, penrisk.campaign.sampling, penrisk.campaign.stats\n"
            "from penrisk.campaign.distributions import Distribution\n"
            "from penrisk.terrain.rocks import RockField\n"
            "Distribution('truncnormal', {'mean': 0.8, 'sd': 0.2, 'low': 0.3, 'high': 1.6}).ppf([0.5])\n"
            "RockField(0.1, 0.2)\n"
            "print(sorted(m for m in sys.modules\n"
            "             if m.startswith(('scipy.stats', 'scipy.integrate', 'scipy.optimize'))))\n")
    assert fresh_python(code) == "[]"
