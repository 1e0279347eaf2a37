# The 25 egg-net runs of egg_net_2025.yaml with 002's reading of the shielding: Kim's factor of
# every crossed layer chained (egg → cage → cage → egg: 0.13 × 0.84² of the current at the far
# side), a sensitivity case (docs/validation.md, egg collection net). Results:
# benchmarks/results/egg_net_2025_chained.csv.
description: 002 egg-net study with Kim's factors chained through every layer
base: ../tuna_cage_egg_net.yaml
groups:
  - name: egg_net_chained
    set:
      hydrodynamics.egg_net_shields: true
      # a step rejected for a rise on a few contact nodes is solved again with those pairs
      # on the penalty's secant (docs/physics.md §13.7): without it 0.6 m/s / 0 N stops at
      # its step budget, Δτ held below 0.06 s by one contact pair
      solver.contact_secant: true
      solver.threads: 1
      output.render: false
      output.snapshots: 0
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
      egg_net.sinker_weight_N: [0.0, 19.6, 39.2, 58.9, 78.5]
