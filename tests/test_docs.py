"""The documentation site builds without a warning, and has its pages.

The build is the one a developer runs, ``sphinx-build -W --keep-going -b html docs OUT``,
on a copy of ``docs/`` (with the README, the CHANGELOG and the campaigns it includes) in a
temporary directory, so that the gallery examples really run (sphinx-gallery skips an
example whose output in the source tree is up to date) and nothing is written into the
working tree.  It needs the ``docs`` extra (part of the ``test`` extra).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

for _module in ("sphinx", "numpydoc", "myst_parser", "sphinx_gallery", "pydata_sphinx_theme"):
    pytest.importorskip(_module, reason="the docs extra is not installed: pip install '.[docs]'")

ROOT = Path(__file__).resolve().parents[1]

# What the build writes into the source tree; a copy starts without it.
_GENERATED = ("_build", "auto_examples", "generated", "sg_execution_times.rst",
              "__pycache__")

# MODEL.md's sections and the anchors of docs/model/baseline.md that carry their numbers
# (code comments cite "docs/model/baseline.md §N"; keep these ids stable).
MODEL_SECTIONS = {
    "§1 Frame and state": "model-frame-and-state",
    "§2 Soil force": "model-soil-force",
    "§3 Load limiter": "model-load-limiter",
    "§4 Integration and outputs": "model-integration-and-outputs",
    "§4.4 Outputs per impact": "model-outputs",
    "§5 Reference configurations": "model-reference-configurations",
    "§6 Where effects plug in": "model-where-effects-plug-in",
    "§7 Young's penetration equation": "model-young",
    "§8 Terrain: stones": "model-terrain-stones",
}

PAGES = (
    "index.html",
    "getting-started.html",
    "changelog.html",
    "campaigns.html",
    "model/index.html",
    "model/baseline.html",
    "model/effects.html",
    "model/planar.html",
    "model/calibration.html",
    "api/index.html",
    "performance.html",
    "auto_examples/index.html",
)

# Objects the API reference must document, page by page.
API_OBJECTS = {
    "penrisk.simulate": ("penrisk.simulate.simulate", "penrisk.simulate.simulate_batch",
                         "penrisk.simulate.ImpactResult"),
    "penrisk.parameters": ("penrisk.parameters.Impact", "penrisk.parameters.Soil"),
    "penrisk.campaign.runner": ("penrisk.campaign.runner.run_campaign",),
    "penrisk.compare.result": ("penrisk.compare.result.compare_drop_tests",),
    "penrisk.measurements.droptests": ("penrisk.measurements.droptests.read_drop_tests",),
    "penrisk.calibration.fit": ("penrisk.calibration.fit.calibrate",),
    "penrisk.calibration.diagnose": ("penrisk.calibration.diagnose.diagnose",),
    "penrisk.effects.registry": ("penrisk.effects.registry.Model",),
    "penrisk.effects.user": ("penrisk.effects.user.effect",),
    "penrisk.model.file": ("penrisk.model.file.read_model_file",),
    "penrisk.plotting.impact": ("penrisk.plotting.impact.plot_impact",),
    "penrisk.empirical.young": ("penrisk.empirical.young.young_depth_m",),
    "penrisk.core.forces": ("penrisk.core.forces.bearing_force",
                            "penrisk.core.forces.friction_force",
                            "penrisk.core.forces.limiter_force"),
    "penrisk.core.stability": ("penrisk.core.stability.check_step",),
    "penrisk.planar": ("penrisk.planar.simulate_planar", "penrisk.planar.PlanarResult"),
    "penrisk.core.planar": ("penrisk.core.planar.soil_load", "penrisk.core.planar.integrate"),
    "penrisk.core.layout": (),
}

GALLERY = ("plot_01_single_impact", "plot_02_campaign_depths", "plot_03_compare_table5")


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """Build the site once for this module; returns the output directory."""
    work = tmp_path_factory.mktemp("docs")
    src = work / "docs"
    shutil.copytree(ROOT / "docs", src, ignore=shutil.ignore_patterns(*_GENERATED))
    for name in ("README.md", "CHANGELOG.md"):
        shutil.copy2(ROOT / name, work / name)
    shutil.copytree(ROOT / "campaigns", work / "campaigns")
    out = work / "html"
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", str(src),
           str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=work)
    log = proc.stdout + proc.stderr
    if proc.returncode != 0:
        problems = [line for line in log.splitlines()
                    if "WARNING" in line or "ERROR" in line or "Error" in line]
        pytest.fail(f"sphinx-build exited {proc.returncode}:\n" + "\n".join(problems[-40:])
                    + "\n--- last lines ---\n" + "\n".join(log.splitlines()[-40:]))
    return out


def test_build_succeeds_with_warnings_as_errors(site):
    assert (site / "index.html").is_file()


@pytest.mark.parametrize("page", PAGES)
def test_page_exists(site, page):
    assert (site / page).is_file(), f"{page} was not built"


def test_model_sections_keep_their_anchors(site):
    html = (site / "model" / "baseline.html").read_text()
    missing = [f"{title} (#{anchor})" for title, anchor in MODEL_SECTIONS.items()
               if f'id="{anchor}"' not in html]
    assert not missing, f"docs/model/baseline.md lost anchors: {missing}"
    # The section numbers are in the headings themselves, as MODEL.md's are cited.
    for n in range(1, 10):
        assert f"§{n} " in html, f"no section §{n} in the baseline page"


def test_model_pages_cover_every_effect_and_the_loop(site):
    effects = (site / "model" / "effects.html").read_text()
    library = sorted(p.stem for p in (ROOT / "src" / "penrisk" / "effects" / "library").glob("*.py")
                     if p.stem != "__init__")
    assert library, "no library effects found"
    for name in library:
        assert f'id="effect-{name.replace("_", "-")}"' in effects, f"effect {name} is not described"
    assert 'id="effect-user"' in effects
    calibration = (site / "model" / "calibration.html").read_text()
    for anchor in ("calibration-calibrate", "calibration-diagnose", "calibration-forward"):
        assert f'id="{anchor}"' in calibration


@pytest.mark.parametrize("module", sorted(API_OBJECTS))
def test_api_page_documents_its_objects(site, module):
    page = site / "api" / "generated" / f"{module}.html"
    assert page.is_file(), f"no API page for {module}"
    html = page.read_text()
    assert f'id="module-{module}"' in html, f"{page.name} does not document the module {module}"
    for obj in API_OBJECTS[module]:
        assert f'id="{obj}"' in html, f"{obj} is not documented on {page.name}"


def test_readme_changelog_and_config_format_are_included(site):
    start = (site / "getting-started.html").read_text()
    assert "What you can do" in start  # a README section
    changelog = (site / "changelog.html").read_text()
    assert "Unreleased" in changelog
    campaigns = (site / "campaigns.html").read_text()
    assert "mml_mars_reference" in campaigns and "rock_abundance" in campaigns


@pytest.mark.parametrize("example", GALLERY)
def test_gallery_example_ran_and_drew(site, example):
    html = (site / "auto_examples" / f"{example}.html").read_text()
    images = re.findall(rf"sphx_glr_{example}_\d+\.png", html)
    assert images, f"{example} drew no figure"
    for image in set(images):
        assert (site / "_images" / image).is_file(), f"{image} is missing"
