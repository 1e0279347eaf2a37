# The 45 runs of egg_net_2025.yaml with the Newton solver (solver.kind: steady). Measured
# with it: 36 of 45 converge within 2500 steps (README, solvers); results in
# benchmarks/results/egg_net_2025_newton.csv
description: 002 egg-net study (as egg_net_2025.yaml) with the Newton solver; README, solvers
base: ../tuna_cage_egg_net.yaml
groups:
  - name: egg_net
    set:
      solver.kind: steady
      solver.pseudo_dt_growth: 1.3
      solver.max_newton_steps: 2500
      solver.threads: 1
      output.render: false
      output.snapshots: 0
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
      egg_net.sinker_weight_N: [0.0, 19.6, 39.2, 58.9, 78.5]
  - name: cage_only
    set:
      solver.kind: steady
      solver.threads: 1
      egg_net.enabled: false
      output.render: false
      output.snapshots: 0
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
  - name: egg_net_no_egg_wake
    set:
      solver.kind: steady
      solver.pseudo_dt_growth: 1.3
      solver.max_newton_steps: 2500
      solver.threads: 1
      hydrodynamics.egg_net_shields: false
      output.render: false
      output.snapshots: 0
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
      egg_net.sinker_weight_N: [0.0, 19.6, 78.5]
