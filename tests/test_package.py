"""The package as a user installs it: what the wheel holds, and shipped data by name."""

import subprocess
import sys
import zipfile

import pytest

import penrisk.cli
from penrisk.campaign import CampaignConfigError, load_campaign, shipped_campaign_names


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                    "-q", "-w", str(out), str(root)], check=True)
    (path,) = out.glob("penrisk-*.whl")
    with zipfile.ZipFile(path) as z:
        def text(suffix):
            return z.read(next(n for n in z.namelist() if n.endswith(suffix))).decode()
        return set(z.namelist()), text("METADATA"), text("entry_points.txt")


def test_the_wheel_ships_campaigns_drop_tests_types_and_license(wheel):
    names, metadata, _ = wheel
    for name in shipped_campaign_names():
        assert f"penrisk/data/campaigns/{name}.toml" in names
    assert "penrisk/data/drop_tests/paper-table5/tests.csv" in names
    assert "penrisk/py.typed" in names
    assert any(n.endswith("licenses/LICENSE") for n in names)
    assert "License-Expression: MIT" in metadata


def test_the_console_command_is_the_entry_point_that_skips_the_last_collection(wheel):
    # `penrisk` must be console(), not main(): main() alone leaves 0.1-0.3 s of exit-time
    # garbage collection in every command.
    _, _, entry_points = wheel
    assert "penrisk = penrisk.cli:console" in entry_points.splitlines()


def test_a_shipped_campaign_runs_by_name(tmp_path, monkeypatch):
    assert {"mml_mars_reference", "rock_abundance_sweep", "lab_drop_tests"} <= set(
        shipped_campaign_names())
    assert load_campaign("mml_mars_reference").name
    with pytest.raises(CampaignConfigError, match="did you mean 'mml_mars_reference'"):
        load_campaign("mml_mars_refrence")
    monkeypatch.chdir(tmp_path)
    assert penrisk.cli.main(["run", "mml_mars_reference", "--samples", "64", "-o", "m.nc"]) == 0
    assert (tmp_path / "m.nc").is_file()
