"""The step of the shielding's fixed point between balances (:class:`AitkenRelaxation`)."""

from __future__ import annotations

import numpy as np


class AitkenRelaxation:
    """Steps of the fixed point f = T(f), T the shielding factors of the balance under the
    factors f: f ← f + ω (T(f) − f), ω from the last two changes r = T(f) − f by Aitken's Δ²
    as dynamic relaxation (Irons & Tuck 1969, Int. J. Numer. Meth. Eng. 1, 275; Küttler &
    Wall 2008, Comput. Mech. 43, 61, eq. 44):

        ω ← −ω r_prev · (r − r_prev) / |r − r_prev|²,

    the first step plain (ω = 1). Where the change flips sign from one refresh to the next
    with a gain G (r ← −G r, the plain refreshes' 2-cycle at a node whose ray grazes a net
    nearly parallel to the flow) ω becomes 1 / (1 + G), the step that lands on the fixed
    point of that linear map. ω is kept at most 1 so that the factors stay between the last
    ones and the new ones, in [0, 1]; a value ≤ 0 (the change grew along the last one, which
    then says nothing of this one: a node whose shadow came or went) starts again with a
    plain step, ω = 1. The fixed point and the test of it (a refresh from the balance changes no
    factor by more than ``solver.shielding_tol``) are those of the plain refreshes."""

    def __init__(self):
        self.omega = 1.0
        self.last: np.ndarray | None = None

    def step(self, old: np.ndarray, new: np.ndarray) -> np.ndarray:
        """The factors to solve the next balance with, from those of the last (``old``) and
        those of its shape (``new``)."""
        r = np.asarray(new, float) - old
        if self.last is not None:
            dr = r - self.last
            den = float(dr @ dr)
            if den > 0:
                w = -self.omega * float(self.last @ dr) / den
                self.omega = min(1.0, w) if w > 0 else 1.0
        self.last = r
        return old + self.omega * r
