"""The kernel compiles once per model variant and is then loaded from the disk cache."""

import json
import os
import subprocess
import sys

import pytest

SCRIPT = """
import json, sys, time
t0 = time.perf_counter()
import penrisk
from penrisk.presets import LAB, WF34
model = penrisk.Model(sys.argv[1:])
penrisk.simulate(penrisk.Impact(LAB, WF34, 9.6), model=model, trace=False)
k = model.kernel.run_batch_adaptive  # the entry point of a simulate under step control
print(json.dumps({"hits": sum(k.stats.cache_hits.values()),
                  "misses": sum(k.stats.cache_misses.values()),
                  "seconds": time.perf_counter() - t0}))
"""


def _run(env, *effects):
    out = subprocess.run([sys.executable, "-c", SCRIPT, *effects], env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


# A model variant: the baseline is built, named and cached by the same code (Model.kernel;
# its source is the template's own), and each start here compiles for a minute of CI.
@pytest.mark.parametrize("effects", [("depth_hardening",)], ids=["variant"])
def test_second_start_loads_compiled_kernel_from_disk(tmp_path, effects):
    env = dict(os.environ, PENRISK_CACHE_DIR=str(tmp_path), NUMBA_CACHE_DIR=str(tmp_path / "nb"))
    first = _run(env, *effects)
    second = _run(env, *effects)
    assert first["misses"] == 1 and first["hits"] == 0
    assert second["hits"] == 1 and second["misses"] == 0
    print(f"\nstart with compile {first['seconds']:.1f} s, from cache {second['seconds']:.1f} s")


def test_the_planar_modules_are_rebuilt_when_any_core_source_changes(monkeypatch, tmp_path):
    """numba's cache index checks only the file of the function it holds, yet the planar
    scalar loop links the force laws of core/forces.py and core/profile.py, and the
    planar lanes inline the scalar loop's laws and call it.  Both are built as variants
    are, under a name that hashes every core source, the lanes on the built planar
    module's laws (not on penrisk.core.planar's own, which a cache could serve stale)."""
    import penrisk
    from penrisk.effects import registry

    key = registry.Model()._key()
    planar, lanes = penrisk.BASELINE.planar, penrisk.BASELINE.planar_lanes
    assert planar.__name__ == f"penrisk_variant_planar_{key}"
    assert lanes.__name__ == f"penrisk_variant_planar_lanes_{key}"
    assert lanes.integrate is planar.integrate and lanes.side_load is planar.side_load
    assert planar.integrate is not penrisk.core.planar.integrate
    # an edit to a force law alone (a file the planar module only imports from): a new key
    sources = registry._core_sources()
    forces = next(p for p in sources if p.name == "forces.py")
    edited = tmp_path / "forces.py"
    edited.write_text(forces.read_text() + "\n# edited\n")
    monkeypatch.setattr(registry, "_core_sources",
                        lambda: [edited if p == forces else p for p in sources])
    edited_key = registry.Model()._key()
    assert edited_key != key
    # edited again in place (the key's digest is kept while no file's time or size moves)
    edited.write_text(edited.read_text() + "# and again\n")
    assert registry.Model()._key() not in (key, edited_key)
