# The study of Lee, Kwon & Ji 2025 (§2.4): five current speeds × five sinker weights on the
# egg collection net, plus the cage without egg net at the same speeds (Fig. 11), plus a
# sensitivity group in which the egg net's own wake is not counted as a shielding layer
# (hydrodynamics.egg_net_shields: false; see the README, egg collection net).
description: 002 egg-net study, 25 + 5 steady runs, and 15 without the egg net's wake
base: ../tuna_cage_egg_net.yaml
groups:
  - name: egg_net
    set:
      # converged egg-net runs take 3e4-2e5 iterations; one still out of balance at 2.5e5
      # is stuck (see the README, egg collection net)
      solver.max_iterations: 250000
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
      egg_net.sinker_weight_N: [0.0, 19.6, 39.2, 58.9, 78.5]
  - name: cage_only
    set:
      egg_net.enabled: false
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
  - name: egg_net_no_egg_wake
    set:
      solver.max_iterations: 250000
      hydrodynamics.egg_net_shields: false
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
      egg_net.sinker_weight_N: [0.0, 19.6, 78.5]
