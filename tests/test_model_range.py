"""Impacts outside what the model was built for give numbers with a warning, not silently."""

import dataclasses
import warnings

import pytest

import penrisk
from penrisk.presets import LAB, WF34
from penrisk.simulate import ModelRangeWarning, V0_MODEL_MAX_MPS


def test_a_buried_probe_is_warned_about():
    soft = dataclasses.replace(WF34, Cms=0.3, Cd=0.05, mu=0.05)
    with pytest.warns(ModelRangeWarning, match="buried"):
        r = penrisk.simulate(penrisk.Impact(LAB, soft, 9.6), trace=False)
    assert r.depth_m > LAB.body_length_m and r.exposed_length_m < 0


def test_a_speed_far_beyond_the_model_is_warned_about_before_the_run():
    impact = penrisk.Impact(LAB, WF34, 1000.0, solver=penrisk.Solver(dt_s=1e-5))
    with pytest.warns(ModelRangeWarning, match=f"beyond the {V0_MODEL_MAX_MPS:g} m/s"):
        with pytest.raises(penrisk.core.stability.StepSizeError):
            # on a fixed step the step check refuses it, after the warning
            penrisk.simulate(impact, trace=False)


def test_an_impact_in_range_gives_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error", ModelRangeWarning)
        out = penrisk.simulate_batch({"v0_mps": [3.1, 9.6]}, base=penrisk.Impact(LAB, WF34, 5.0))
    assert (out["exposed_length_m"] > 0).all()
