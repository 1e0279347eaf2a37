# The runs of egg_net_2025.yaml's egg_net and cage_only groups from initial positions perturbed
# by a seeded random 1e-9 relative (as another CPU's last bits would): every depth should
# match the unperturbed sweep's within 1 cm (docs/validation.md, egg collection net).
description: 002 egg-net study from initial positions perturbed by 1e-9 relative
base: ../tuna_cage_egg_net.yaml
groups:
  - name: egg_net
    set:
      solver.initial_perturbation: 1.0e-9
      solver.perturbation_seed: 7
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
      egg_net.sinker_weight_N: [0.0, 19.6, 39.2, 58.9, 78.5]
  - name: cage_only
    set:
      egg_net.enabled: false
      solver.initial_perturbation: 1.0e-9
      solver.perturbation_seed: 7
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
