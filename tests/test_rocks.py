"""A rock met by the nose at impact (kernel.rock_collision), against the paper's stone tests."""

import dataclasses as dc

import pytest

import penrisk
from penrisk.presets import LAB, WF34

BASE = penrisk.Impact(LAB, WF34, 9.6)


def _run(rock_d, f_lim=6240.0, **kw):
    probe = dc.replace(LAB, limiter=dc.replace(LAB.limiter, f_lim_N=f_lim))
    return penrisk.simulate(dc.replace(BASE, probe=probe, rock_diameter_m=rock_d, **kw))


def test_collision_keeps_momentum_and_the_payload_speed():
    r = _run(0.2)
    m_rock = 2700.0 * 3.141592653589793 * 0.2**3 / 6.0
    assert r.trace.v_mps.values[0] == pytest.approx(LAB.m_prim_kg * 9.6 / (LAB.m_prim_kg + m_rock))
    assert r.trace.u_mps.values[0] == 9.6
    # soil + limiter work balance after the collision: a bookkeeping error there would be
    # of the collision's energy (1e-2 and more); what is left is the step control's own
    # error at the default 1e-5 m (1.4e-6 here, 1.9e-7 at 1e-6 m; the bound of
    # test_step_control's energy balance)
    assert abs(r.energy_residual) < 1e-5


def test_radius_size_stones_change_little():
    """Tests #5, #6, #11: penetrator-radius stones, depth within a few cm of stone-free."""
    free, stone = _run(0.0), _run(0.1)
    assert stone.depth_m == pytest.approx(free.depth_m, rel=0.05)
    assert stone.crush_mm == 0.0


def test_diameter_size_stone_is_much_shallower_and_crushes_the_limiter():
    """Tests #13/#14: 0.315 and 0.377 m (against 0.60-0.62 m stone-free), 15-18 mm crush."""
    free, stone = _run(0.0), _run(0.2)
    assert 0.25 < stone.depth_m < 0.45 and stone.depth_m < 0.7 * free.depth_m
    assert stone.crush_mm > 5.0 and free.crush_mm == 0.0


def test_larger_rock_stops_the_probe_and_bottoms_the_soft_limiter():
    """Test #12 (3.31 kN limiter fully crushed on a big stone): failure for larger rocks."""
    r = _run(0.3, f_lim=3310.0)
    assert r.bottomed and r.depth_m < 0.3


def test_rigid_probe_meets_the_rock_as_one_body():
    probe = dc.replace(LAB, limiter=None)
    r = penrisk.simulate(dc.replace(BASE, probe=probe, rock_diameter_m=0.2))
    m_rock = 2700.0 * 3.141592653589793 * 0.2**3 / 6.0
    m = LAB.m_prim_kg + LAB.m_payload_kg
    assert r.trace.v_mps.values[0] == pytest.approx(m * 9.6 / (m + m_rock))
    assert abs(r.energy_residual) < 1e-6
