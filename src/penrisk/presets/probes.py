"""Probe presets.

Source: Feldmann et al., "Numerical and Experimental Investigations of the Impact
Dynamics of a Planetary Exploration Penetrator Probe" (the reference paper,
``shared/reference/penetrator-impact-paper.txt``): Table 1 geometry, section 2.4 masses
and limiters; docs/model/baseline.md for the values the paper does not give.
"""

from penrisk.parameters import G_EARTH, G_MARS, LoadLimiter, Probe

# Table 1: D = 200 mm, L_z = 600 mm (cylinder), L_n = 280 mm (tangent ogive), R_n = 442 mm.
_D_M = 0.200
_L_BODY_M = 0.600 + 0.280  # docs/model/baseline.md: L_body is nose plus cylinder
_L_NOSE_M = 0.280
_R_OGIVE_M = 0.442

# Both lab limiters are 98 mm long; test #12 ("completely crushed") crushed 86.4 mm,
# which we take as the usable stroke.
_LAB_STROKE_M = 0.0864
# k_LL is not in the paper (docs/model/baseline.md choice): 1.5 mm elastic compression at the 6.24 kN
# crush force, i.e. 4.16 MN/m.  The same limiter body with the 3.31 kN insert keeps that
# stiffness (0.8 mm elastic), so `--set limiter.f_lim_N=3310` changes only the crush force.
_LAB_K_LL_NPM = 6240.0 / 1.5e-3

LAB = Probe(
    name="lab",
    m_prim_kg=33.2,
    m_payload_kg=22.2,
    diameter_m=_D_M,
    body_length_m=_L_BODY_M,
    nose_length_m=_L_NOSE_M,
    ogive_radius_m=_R_OGIVE_M,
    limiter=LoadLimiter(f_lim_N=6240.0, k_ll_Npm=_LAB_K_LL_NPM, stroke_m=_LAB_STROKE_M),
    gravity_mps2=G_EARTH,
    source="Test penetrator, paper Table 1 and section 2.4 (33.2 kg + 22.2 kg, "
           "6.24 kN limiter, 86.4 mm usable crush); k_LL: 1.5 mm elastic at F_lim (docs/model/baseline.md choice)",
)

# Micro Mars Lander (docs/model/baseline.md choices): 30 kg at impact, of which 10 kg payload; limiter
# sized for 250 g on the payload (10 kg * 250 * g0 = 24.5 kN), the lab's 86.4 mm stroke,
# 1.5 mm elastic compression at F_lim.
_MML_F_LIM_N = 24.5e3
MML = Probe(
    name="mml",
    m_prim_kg=20.0,
    m_payload_kg=10.0,
    diameter_m=_D_M,
    body_length_m=_L_BODY_M,
    nose_length_m=_L_NOSE_M,
    ogive_radius_m=_R_OGIVE_M,
    limiter=LoadLimiter(f_lim_N=_MML_F_LIM_N, k_ll_Npm=_MML_F_LIM_N / 1.5e-3, stroke_m=0.0864),
    gravity_mps2=G_MARS,
    source="Micro Mars Lander, paper section 1.1 (30 kg incl. 10 kg payload, 200-300 g) and "
           "Table 1 geometry; 20 + 10 kg, 24.5 kN limiter for 250 g (docs/model/baseline.md choices)",
)
