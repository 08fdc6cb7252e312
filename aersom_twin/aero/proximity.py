"""Surface proximity (compiled): ground effect on the wake side of a rotor, ceiling effect on its inflow side.

The distances come from ray casts along each rotor's axis, which the integrator does (MuJoCo ``mj_ray``
from the hub along -z_R for the ground, +z_R for the ceiling; ``inf`` when nothing is hit), and the twin
passes the distance along the axis. Both models were fitted with the rotor parallel to the surface, where
that is the perpendicular distance of their image method. For a rotor inclined to the surface (the
tilted rotors over a floor, any rotor beside a curved blade) the axial distance, d / cos(incidence), is
taken: assumed, so that the effect fades as the wake meets the surface obliquely (a 30 deg tilted rotor
over level ground gets ~3/4 of the excess at its hub height) and vanishes for a surface the axis only
grazes, where the perpendicular distance would go to zero and give the full capped effect to a wake that
slides along the surface. An extrapolation either way: neither fit covers inclined rotors.
"""

from __future__ import annotations

from numba import njit

from aersom_twin.aero.coefficients import _JIT


@njit(**_JIT)
def ground_effect_ratio(d_m, radius_m, cap_radii, v_inplane_m_s, v_induced_m_s):
    """T_IGE / T_OGE at equal rotor speed, Cheeseman & Bennett (ARC R&M 3021, 1955):
    1 / (1 - (R / 4z)^2 / (1 + (V / v_i)^2)), V the in-plane airspeed (the wake is blown back and the
    image weakens). At hover: 1 / (1 - (R/4z)^2). ``d_m`` is capped below at ``cap_radii`` R (the formula
    diverges at z = R/4 and was validated above ~R/2); ``inf`` gives 1."""
    z = d_m
    z = max(z, cap_radii * radius_m)
    q = (radius_m / (4.0 * z)) ** 2
    if v_induced_m_s > 0.0:
        q = q / (1.0 + (v_inplane_m_s / v_induced_m_s) ** 2)
    return 1.0 / (1.0 - q)


@njit(**_JIT)
def ceiling_effect_ratio(d_m, radius_m, k1, k2_radii, cap_radii):
    """T / T_inf at equal rotor speed for a surface on the inflow side at ``d_m`` along the axis,
    Sanchez-Cuevas, Heredia & Ollero (ICUAS 2017): 1 / (1 - (1/K1) (R / (d + K2))^2), K2 in rotor radii
    here (params.AeroParams: the fit's K2 scaled with the rotor, an extrapolation for this rotor).
    ``d_m`` capped below at ``cap_radii`` R; ``inf`` gives 1."""
    d = d_m
    d = max(d, cap_radii * radius_m)
    q = (radius_m / (d + k2_radii * radius_m)) ** 2 / k1
    return 1.0 / (1.0 - q)
