"""How crossings along a ray make layers (physics/shielding.py, docs/physics.md §6.2), and the
step of the shielding's fixed point (solvers/fixed_point.py): no factor jumps as a crossing
moves along the flow, so a node's factor is a continuous function of the shape and the
refreshes from balances can settle."""

import numpy as np
import pytest

from taichi_cage.physics.shielding import shielding_factors
from taichi_cage.solvers.fixed_point import AitkenRelaxation

R = 0.85  # a constant factor per layer (000's model scale)
GAP = 1.0  # min_gap: the solvers' virtual mesh
FLOW = np.array([1.0, 0.0, 0.0])
NODE = np.array([0.0, 0.3, 0.2])  # the probe, away from the panels' diagonals


def square(x0, y=(-1.0, 1.0), z=(-1.0, 1.0)):
    """A panel across the flow at x = x0: its four corners and two triangles."""
    corners = np.array([[x0, y[0], z[0]], [x0, y[1], z[0]], [x0, y[1], z[1]],
                        [x0, y[0], z[1]]])
    return corners, np.array([[0, 1, 2], [0, 2, 3]])


def factor(panels, nets=None, node_net=1):
    """The probe's factor behind ``panels`` (corner and triangle arrays), of nets ``nets``."""
    nets = [1] * len(panels) if nets is None else nets
    points, tris, tri_net = [NODE[None, :]], [], []
    for (corners, t), net in zip(panels, nets, strict=True):
        tris.append(t + sum(len(p) for p in points))
        points.append(corners)
        tri_net += [net] * len(t)
    points = np.concatenate(points)
    node_nets = np.full(len(points), 0)
    node_nets[0] = node_net
    tris = np.concatenate(tris)
    return shielding_factors(points, tris, np.full(len(tris), 0.2), FLOW, mode="constant",
                             constant_factor=R, min_gap=GAP, node_net=node_nets,
                             triangle_net=np.array(tri_net))[0]


def test_crossings_parting_along_the_flow_count_between_one_and_two_layers():
    """Two panels of one net across the ray, 10 m upstream of the node, the second a distance
    d further: one layer together, two once 2 g apart, 1 + d / 2 g between (the stated
    slabs 2 g thick); with crossings within g one layer and two beyond, the factor jumped by
    a whole layer at d = g."""
    for d in np.linspace(0.0, 3.0 * GAP, 31):
        got = factor([square(-10.0), square(-10.0 - d)])
        want = R ** (1.0 + min(d, 2.0 * GAP) / (2.0 * GAP))
        assert got == pytest.approx(want, rel=1e-12), d


def test_a_fold_of_the_nodes_own_net_fades_in_over_two_meshes():
    """A panel of the node's own net a upstream of it counts as a layer in proportion to
    a / 2 g up to 2 g (Kim's reduction is the wake of a distinct layer; half a layer at g);
    a panel of another net counts fully however close (the egg net 0.4 m outside the cage
    net). Counted only beyond g, it jumped from none to a layer there."""
    for a in np.linspace(0.01, 3.0 * GAP, 30):
        own = factor([square(-a)])
        assert own == pytest.approx(R ** min(1.0, a / (2.0 * GAP)), rel=1e-12), a
        assert factor([square(-a)], nets=[2]) == pytest.approx(R, rel=1e-12), a


def test_a_crossing_of_vanishing_weight_changes_nothing():
    """Two full crossings 1.2 g apart and, between them, the fringe of a third panel whose
    edge the ray passes just outside (its weight a few 1e-6): the factor is that of the two
    alone to that weight. Chaining crossings closer than g into one layer, the third joined
    the other two into one."""
    two = [square(-10.0), square(-10.0 - 1.2 * GAP)]
    alone = factor(two)
    # the third panel's edge at y = 0.3 + δ: its fringe (a quarter of its 2 m height over
    # that edge) ends at δ = 0.5
    third = square(-10.0 - 0.6 * GAP, y=(0.8 - 1e-6, 2.8 - 1e-6))
    with_third = factor(two + [third])
    assert abs(np.log(with_third) - np.log(alone)) <= 1e-5 * abs(np.log(R))
    assert alone == pytest.approx(R ** 1.6, rel=1e-12)


def test_aitken_steps_settle_a_two_cycle_of_the_refreshes():
    """A factor whose refresh flips it about its fixed point (T(f) = 1.2 − f: the plain
    refreshes 0.9 → 0.3 → 0.9 → …) next to one that settles at once: Aitken's steps reach
    the fixed point in a few refreshes, the plain ones never, and each step stays between
    the old and the new factors."""
    def refresh(f):
        return np.array([1.2 - f[0], 0.8])

    relax, f = AitkenRelaxation(), np.array([0.9, 1.0])
    for _ in range(6):
        new = refresh(f)
        step = relax.step(f, new)
        assert np.all((step >= np.minimum(f, new)) & (step <= np.maximum(f, new)))
        f = step
    assert np.abs(refresh(f) - f).max() < 1e-9
    plain = np.array([0.9, 1.0])
    for _ in range(6):
        plain = refresh(plain)
    assert np.abs(refresh(plain) - plain).max() == pytest.approx(0.6)
