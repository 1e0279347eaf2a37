# Model-scale cage after the Lader & Enerhaug tank test used by Lee et al. 2008 (Ocean Eng. 35,
# §3.4): 1.435 m diameter, 1.435 m deep, nylon knotless netting, 32 mm mesh (16 mm bars),
# 1.8 mm twine, 16 sinkers on the lower edge. Coarse by default: the test suite runs it.
name: model_cage_lader
description: 1.435 m model cage, 16 sinkers of 0.6 kg on the lower edge
current:
  speed_m_s: 0.2
cage:
  diameter_m: 1.435
  depth_m: 1.435
  meshes_around: 16
  meshes_deep: 6
  bottom_meshes_radial: 4
  bottom_net_slack: 0.0
  net:
    material: PA
    diameter_m: 0.0018
    mesh_bar_m: 0.016
    density_kg_m3: 1140.0     # polyamide
    # secant modulus at 5 % strain of Zhao et al. 2007 eq. 8 PA law (C1 = 784.9e6,
    # C2 = 1.6988), divided by the 60 % x 60 % effective area/modulus rule of Lee et al. 2008
    youngs_modulus_Pa: 3.4e8
  side_ropes:
    count: 0
  upper_rim:
    tubes: []
  lower_rim:
    enabled: false
  bottom_sinkers:
    count: 0
  lower_edge_sinkers:
    count: 16
    weight_in_water_N: 5.35     # 0.6 kg of lead (11,340 kg/m3) in water
    density_kg_m3: 11340.0
    diameter_m: 0.04
solver:
  kind: steady
  residual_tol_N: 1.0e-4    # the balance's largest residual with stop: absolute
output:
  snapshots: 0
