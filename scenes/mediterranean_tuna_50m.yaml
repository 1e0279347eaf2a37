# 50 m Mediterranean tuna cage of Lee et al. 2008 (Ocean Eng. 35), §3.5 (PHYSICS.md §6.4), on a
# free floating collar. DRAFT: no moorings yet (a `moorings:` section attaching lines to
# nodes of `collar.outer` is being built), so it runs in still water only: in a current or
# waves an unmoored collar drifts away. 000's load cases once moored: currents 0.2-0.8 m/s;
# regular waves H 6 m, lambda 156 m, T 10 s with a 0.7 m/s current (transient solver).
name: mediterranean_tuna_50m
description: 50 m x 20 m tuna cage, PES Raschel 4 mm / 55 mm, free PE collar 508 mm, 12,828 N sinkers
water:
  density_kg_m3: 1025.0   # sea water (PHYSICS.md conventions; 000 gives none)
  # depth_m: 000 §3.5 gives no water depth; needed (with waves) once the moorings exist
current:
  speed_m_s: 0.0          # still water: unmoored (see above)
cage:
  diameter_m: 50.0        # 000 §3.5: diameter 50 m (collar circumference 157 m = pi x 50 m)
  depth_m: 20.0           # 000 §3.5: depth 20 m
  # 000 §3.5: 300 mass points on the collar = 4 cuboid corners x 75 stations; 76 columns here
  # (an even count keeps the panels mirror-symmetric about the current axis)
  meshes_around: 76
  # 000 §3.5: the netting's 1,701,999 knots grouped into 1412 mass points; 76 x 19 rings =
  # 1444 on the side net
  meshes_deep: 18
  # 000 §3.5 says nothing of a bottom panel; a bottom net of 8 rings is a modelling choice
  bottom_meshes_radial: 8
  net:
    material: PES         # 000 §3.5: PES (polyester) Raschel netting
    diameter_m: 0.004     # 000 §3.5: twine 4 mm
    mesh_bar_m: 0.055     # 000 §3.5: mesh bar 55 mm
    density_kg_m3: 1380.0 # polyester fibre (Morton & Hearle, Physical Properties of Textile Fibres)
    youngs_modulus_Pa: 1.0e10  # polyester yarn, same source (as the egg net's PET default)
  side_ropes:
    count: 0              # 000 §3.5 describes no vertical ropes
  upper_rim:
    free: true
    # 000 §3.5: one PE floating tube, 50.8 cm diameter, 46.2 mm wall (SDR 11), on the net's
    # circle (the net's top ring is sewn onto it: shared nodes). 000 quotes a total buoyancy of
    # 174,440 N for the 157 m; the pipe's full displacement is pi 0.254^2 x 157 m x rho g =
    # 320 kN and its weight ~98 kN, and 000 does not say how its figure is defined, so the
    # scene uses the pipe's geometry.
    tubes:
      - {tube_diameter_m: 0.508, circle_diameter_m: 50.0, wall_thickness_m: 0.0462}
    # density, modulus and Morison coefficients: the defaults (PE 100, 001 §2.3.1)
  lower_rim:
    enabled: false        # 000 §3.5: weighted by sinkers, no bottom ring
  bottom_sinkers:
    count: 0
  # 000 §3.5: total sinking force 12,828 N; how it is distributed is not given: here one
  # sinker per column on the net's lower edge (76 x 168.8 N), iron
  lower_edge_sinkers:
    count: 76
    weight_in_water_N: 168.789   # 12,828 N / 76
    density_kg_m3: 7850.0
    diameter_m: 0.15
hydrodynamics:
  twine_drag: reynolds    # Choo & Casarella (Zhao et al. 2007 eq. 15)
  shielding: constant
  shielding_factor: 0.93  # 000: full-scale velocity reduction factor
solver:
  kind: steady
  residual_tol_N: 1.0
  volume_tol: 1.0e-5
output:
  snapshots: 0
