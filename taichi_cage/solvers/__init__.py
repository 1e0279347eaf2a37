"""Solvers sharing one interface: ``make_solver(scene.solver).run(simulation, monitor) ->
SolveResult`` (:mod:`.registry`: what other code asks about a kind). The names below are
imported when first asked for, so the registry is read without loading Taichi."""

import importlib

from .registry import make_solver

_HOMES = {"Diverged": "base", "SolveResult": "base", "RK4": "explicit",
          "SymplecticEuler": "explicit", "UnstableTimeStep": "explicit",
          "ImplicitSolver": "implicit", "Monitor": "monitor", "NewtonSolver": "newton",
          "RelaxationSolver": "relaxation"}


def __getattr__(name):
    if name in _HOMES:
        return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["Diverged", "Monitor", "SolveResult", "RK4", "SymplecticEuler", "ImplicitSolver",
           "NewtonSolver", "RelaxationSolver", "UnstableTimeStep", "make_solver"]
