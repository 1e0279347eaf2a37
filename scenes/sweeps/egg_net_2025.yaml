# The study of Lee, Kwon & Ji 2025 (§2.4): five current speeds × five sinker weights on the
# egg collection net, plus the cage without egg net at the same speeds (Fig. 11), plus a
# sensitivity group with the egg net's wake counted as a recovering wake
# (hydrodynamics.wake: recovering; docs/validation.md, egg collection net). Kim's factors chained through
# every layer, 002's reading: egg_net_2025_chained.yaml.
description: 002 egg-net study, 25 + 5 steady runs, and 15 with the egg net's recovering wake
base: ../tuna_cage_egg_net.yaml
groups:
  - name: egg_net
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
      egg_net.sinker_weight_N: [0.0, 19.6, 39.2, 58.9, 78.5]
  - name: cage_only
    set:
      egg_net.enabled: false
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
  - name: egg_net_recovering_wake
    set:
      hydrodynamics.egg_net_shields: true
      hydrodynamics.wake: recovering
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
      egg_net.sinker_weight_N: [0.0, 19.6, 78.5]
