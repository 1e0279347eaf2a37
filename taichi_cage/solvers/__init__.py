"""Solvers sharing one interface: ``solver.run(system, scene, monitor) -> SolveResult``."""

from .base import Diverged, Monitor, SolveResult
from .explicit import RK4, SymplecticEuler, UnstableTimeStep
from .steady import SteadySolver

SOLVERS = {"steady": SteadySolver, "rk4": RK4, "symplectic_euler": SymplecticEuler}


def make_solver(kind: str):
    return SOLVERS[kind]()


__all__ = ["Diverged", "Monitor", "SolveResult", "RK4", "SymplecticEuler", "SteadySolver",
           "UnstableTimeStep", "SOLVERS", "make_solver"]
