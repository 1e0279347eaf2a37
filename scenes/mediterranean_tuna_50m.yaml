# 50 m Mediterranean tuna cage of Lee et al. 2008 (Ocean Eng. 35), §3.5 (docs/physics.md §14.4),
# on a free floating collar moored by eight lines. 000's load cases: currents 0.2-0.8 m/s; regular
# waves H 6 m, lambda 156 m, T 10 s with a 0.7 m/s current, the waves running with the current.
# As given this is 000's wave case (H 6 m, T 10 s + 0.7 m/s):
#   taichi-cage run scenes/mediterranean_tuna_50m.yaml --out runs/med \
#       --set waves.height_m=6 --set waves.period_s=10
# and with --set waves.kind=none the current-only case.
# (benchmarks/mediterranean_000.py runs both and compares with 000's +180 %).
name: mediterranean_tuna_50m
description: 50 m x 20 m tuna cage, PES Raschel 4 mm / 55 mm, free PE collar 508 mm, 12,828 N sinkers
water:
  density_kg_m3: 1025.0   # sea water (docs/physics.md §1.2; 000 gives none)
  # 000 gives no water depth. Its wave length, 156 m for T = 10 s, is the deep-water one
  # (g T^2 / 2 pi = 156.1 m; no Doppler shift by the current either), so 000 took deep water;
  # 80 m (> lambda / 2) gives tanh(k d) > 0.996, i.e. deep-water kinematics within 0.5 %.
  depth_m: 80.0
current:
  speed_m_s: 0.7          # 000 §3.5: the current with its waves (direction +x)
waves:
  # 000 §3.5; the current-only case: --set waves.kind=none. Our period is the apparent one
  # (fixed observer) with the Doppler shift on the following current, so the 0.7 m/s current
  # lengthens the wave to ~170 m (000: 156 m, no shift).
  kind: regular
  height_m: 6.0
  period_s: 10.0
cage:
  diameter_m: 50.0        # 000 §3.5: diameter 50 m (collar circumference 157 m = pi x 50 m)
  depth_m: 20.0           # 000 §3.5: depth 20 m
  # 000 §3.5: 300 mass points on the collar = 4 cuboid corners x 75 stations (Table 6: 2 m
  # lengthwise, 0.46 m crosswise springs); 80 columns here, one collar node each (a multiple of
  # 8 puts a collar node at each line's angle and keeps the cage mirror-symmetric about the
  # current axis)
  meshes_around: 80
  # 000 §3.5: the netting's 1,701,999 knots grouped into 1412 mass points; 80 x 19 rings =
  # 1520 on the side net
  meshes_deep: 18
  # 000 §3.5 names no bottom panel, but its knot count implies one: a 55 mm bar square mesh
  # fully open has one knot per 0.055^2 m^2, and 1,701,999 knots x 0.003025 m^2 = 5148 m^2 =
  # side (pi 50 x 20 = 3142 m^2) + bottom (pi 25^2 = 1963 m^2) within 1 %. 4 rings here: the
  # bottom's innermost nodes set the stable step (8 rings halve it to 3e-4 s)
  bottom_meshes_radial: 4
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
  # sinker per column on the net's lower edge (80 x 160.35 N), iron
  lower_edge_sinkers:
    count: 80
    weight_in_water_N: 160.35    # 12,828 N / 80
    density_kg_m3: 7850.0
    diameter_m: 0.15
hydrodynamics:
  twine_drag: reynolds    # Choo & Casarella (Zhao et al. 2007 eq. 15)
  shielding: constant
  shielding_factor: 0.93  # 000: full-scale velocity reduction factor
moorings:
  # 000 Table 6 (garbled in the PDF text; columns mass / projected area / stiffness / initial
  # length, rows floating collar (a lengthwise, b crosswise spring), cage netting, mooring
  # line). Read as: collar 4.76 kg, 0.254 m^2, 8,160,053 (a) / 39,372,206 (b) N/m, 2 / 0.46 m;
  # netting 0.40 kg, 0.53 m^2, 322,254 N/m, 2 m; mooring line 20.74 kg, 0.86 m^2,
  # 11,836,048 N/m, 15.5 m. Checks of that reading: collar 0.508 m x 2 m / 4 corners =
  # 0.254 m^2; netting 1,701,999 knots x 2 bars x 0.055 m x 0.004 m / 1412 points = 0.53 m^2;
  # 0.46 m = the collar's wall centre-line diameter 0.508 - 0.0462 m.
  # The line element of 15.5 m then gives: diameter 0.86 / 15.5 = 0.0555 m, mass
  # 20.74 / 15.5 = 1.338 kg/m, EA = 11,836,048 x 15.5 = 1.8346e8 N. 000 names no line
  # material and no density; polyester (1380 kg/m^3, as the net's twine, Morton & Hearle)
  # is assumed, so the line sinks with 3.38 N/m in water. The projected area fixes the drag
  # diameter; C_n 1.2, C_t 0.1 (rope preset, docs/physics.md §5.6).
  line_types:
    table6: {preset: rope, diameter_m: 0.0555, mass_kg_m: 1.338, axial_stiffness_N: 1.8346e8,
             density_kg_m3: 1380.0}
  # Layout: 000 gives none (Fig. 15 shows it, its text does not). Assumed: eight single lines at
  # 45 deg from the current axis, each fastened to the collar's outer pipe at its own angle
  # (no bridles, no buoys or clumps: 000 names none), 16 of Table 6's 15.5 m elements = 248 m
  # (scope 3.1 at 80 m). Anchors at 255 m from the centre: the longest span that keeps the
  # line's end on the seabed at rest (no uplift on the anchor: drag-embedment anchors are
  # not meant to take it, DNV-OS-E301; 255.4 m on the inextensible catenary, rounded down):
  # 1.0 kN pretension.
  # 000's "upper side mooring line" at point A (Fig. 15, 17) is read as the upstream line (the
  # current comes from 180 deg) at its collar end: m180 (its mirror pairs: m135/m225 ...).
  lines:
    - {name: m000, line_type: table6, length_m: 248.0, segments: 16,
       anchor: {radius_m: 255.0, angle_deg: 0.0},
       fairlead: {node_set: collar.outer, angle_deg: 0.0}}
    - {name: m045, line_type: table6, length_m: 248.0, segments: 16,
       anchor: {radius_m: 255.0, angle_deg: 45.0},
       fairlead: {node_set: collar.outer, angle_deg: 45.0}}
    - {name: m090, line_type: table6, length_m: 248.0, segments: 16,
       anchor: {radius_m: 255.0, angle_deg: 90.0},
       fairlead: {node_set: collar.outer, angle_deg: 90.0}}
    - {name: m135, line_type: table6, length_m: 248.0, segments: 16,
       anchor: {radius_m: 255.0, angle_deg: 135.0},
       fairlead: {node_set: collar.outer, angle_deg: 135.0}}
    - {name: m180, line_type: table6, length_m: 248.0, segments: 16,
       anchor: {radius_m: 255.0, angle_deg: 180.0},
       fairlead: {node_set: collar.outer, angle_deg: 180.0}}
    - {name: m225, line_type: table6, length_m: 248.0, segments: 16,
       anchor: {radius_m: 255.0, angle_deg: 225.0},
       fairlead: {node_set: collar.outer, angle_deg: 225.0}}
    - {name: m270, line_type: table6, length_m: 248.0, segments: 16,
       anchor: {radius_m: 255.0, angle_deg: 270.0},
       fairlead: {node_set: collar.outer, angle_deg: 270.0}}
    - {name: m315, line_type: table6, length_m: 248.0, segments: 16,
       anchor: {radius_m: 255.0, angle_deg: 315.0},
       fairlead: {node_set: collar.outer, angle_deg: 315.0}}
solver:
  # transient: 000's waves; the stable explicit step is printed at the start (5.8e-4 s here)
  kind: symplectic_euler
  dt_s: 5.0e-4
  t_end_s: 100.0          # 20 s ramp-up + 8 wave periods
  ramp_s: 20.0
  check_interval: 200
  threads: 1
output:
  snapshots: 0
