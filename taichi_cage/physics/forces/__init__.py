"""Force components, one module each, composed by :class:`taichi_cage.physics.system.Simulation`.

Every component is a ``ti.data_oriented`` object whose ``ti.func`` methods are called inside the
simulation's kernels (one launch evaluates them all):

* :mod:`.springs` — axial tension of bars, ropes and lines, and the bars' cross-flow drag;
* :mod:`.node_loads` — weight, buoyancy with the surface wetting band, sphere drag, Morison
  inertia;
* :mod:`.flow` — the water velocity at the nodes: current, shielding factors, waves;
* :mod:`.seabed` — penalty reaction and Coulomb friction of a flat seabed;
* :mod:`.external` — constant nodal loads (a moored body's steady load);
* :mod:`.contact` — penalty contact between two nets, found by spatial hashing (a package:
  law, hash, pairs, their tangent).

The shared laws (:mod:`.drag`, :mod:`.wetting`, :mod:`.hertz`) have one definition each.
"""
