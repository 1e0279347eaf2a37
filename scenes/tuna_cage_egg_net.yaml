# The 25 m tuna cage of Lee, Kwon & Ji 2025 with its egg collection net (Table 1): PET, twine
# 353 µm, mesh bar 818 µm, Sn 0.6768, 25.8 m across, 2.6 m high, outside the top of the cage
# net, sinkers every 1 m along its lower edge. Penalty contact between the two nets.
name: tuna_cage_egg_net_002
description: 002 cage with egg collection net; sinkers 0-78.5 N, currents 0.2-0.6 m/s
current:
  speed_m_s: 0.2
cage:
  diameter_m: 25.0
  depth_m: 15.0
  meshes_around: 72
  meshes_deep: 14
  bottom_meshes_radial: 11
egg_net:
  enabled: true
  diameter_m: 25.8
  height_m: 2.6
  meshes_deep: 4
  sinker_weight_N: 0.0      # the paper: 0, 19.6, 39.2, 58.9, 78.5
  sinker_spacing_m: 1.0
contact:
  thickness_m: 0.02
  stiffness: auto
hydrodynamics:
  twine_drag: reynolds
  shielding: kim2009
  # the egg net's own wake is not counted as a shielding layer: of the three readings of
  # 002's egg → cage → cage → egg shielding (not counted; the recovering wake,
  # hydrodynamics.wake: recovering; Kim's factors chained, 0.13 × 0.84² of the current at the
  # far side) this one reproduces 002's egg-net depths best (docs/validation.md, egg collection net)
  egg_net_shields: false
solver:
  # Newton statics (docs/physics.md §13.7): 400-700 pseudo steps over 002's egg-net runs
  # with a growth of the pseudo step of 1.3, the setting the study was measured with (at
  # 0.6 m/s / 78.5 N the default 1.6 took 528 steps and 2.0 430, against 459; same answer)
  kind: steady
  pseudo_dt_growth: 1.3
  # a budget, not a tolerance: the study's hardest case (the recovering wake at 0.6 m/s
  # without sinkers, whose path the last bits decide) has taken 2003-6013 steps, to balances
  # within 0.05 pp of one another (docs/validation.md, Convergence)
  max_newton_steps: 8000
output:
  snapshots: 5
  render: true
