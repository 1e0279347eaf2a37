# 25 m Pacific bluefin tuna cage of Lee, Kwon & Ji 2025 (JMSE 13:1762), Table 1, without the
# egg collection net. Upper rim held fixed in its initial position, as in the paper.
name: tuna_cage_002
description: 25 m x 15 m tuna cage, PE net 4 mm / 35.35 mm, steel lower rim 18,482 N in water
water:
  density_kg_m3: 1025.0
current:
  speed_m_s: 0.4          # the paper runs 0.2, 0.3, 0.4, 0.5, 0.6
  direction_deg: 0.0      # towards +x ("west to east")
cage:
  diameter_m: 25.0
  depth_m: 15.0
  meshes_around: 72       # virtual meshes (mesh grouping); 24 side ropes on every 3rd column
  meshes_deep: 14
  bottom_meshes_radial: 11
  bottom_net_slack: 0.005
  net:
    material: PE
    diameter_m: 0.004
    mesh_bar_m: 0.03535
    density_kg_m3: 940.0  # SG 0.94
    youngs_modulus_Pa: 1.22e9
  side_ropes:             # 24 (the default; one a column on a coarser cage)
    diameter_m: 0.030
  lacing_ropes:
    diameter_m: 0.024
  upper_rim:
    tubes:
      - {tube_diameter_m: 0.400, circle_diameter_m: 25.4}
      - {tube_diameter_m: 0.400, circle_diameter_m: 26.5}
      - {tube_diameter_m: 0.315, circle_diameter_m: 27.6}
  lower_rim:
    tube_diameter_m: 0.050
    weight_in_water_N: 18482.0
  bottom_sinkers:
    count: 2
    weight_in_water_N: 245.3
hydrodynamics:
  twine_drag: reynolds    # Choo & Casarella (Zhao et al. 2007 eq. 15)
  shielding: kim2009      # Lee et al. 2025 eq. 10
solver:
  kind: steady
output:
  snapshots: 5
  render: true
