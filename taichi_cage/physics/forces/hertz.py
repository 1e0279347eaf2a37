"""Hertz's contact stiffness of two twines (002 eqs. 12-13), in plain Python: the scene's
options compute it without loading Taichi (docs/physics.md §11.2)."""

import math


def hertz_alpha(r_i, e_i, nu_i, r_j, e_j, nu_j) -> float:
    """002 eqs. 12-13: α = (4/3)(1/σ) sqrt(R_i R_j / (R_i + R_j)),
    σ = (1 − ν_i²)/E_i + (1 − ν_j²)/E_j. In Hertz's law α has units N/m^1.5 (F = α δ^1.5);
    002 applies it linearly, F = α δ, which is what is done here (N/m per virtual contact)."""
    sigma = (1 - nu_i**2) / e_i + (1 - nu_j**2) / e_j
    return 4.0 / 3.0 / sigma * math.sqrt(r_i * r_j / (r_i + r_j))
