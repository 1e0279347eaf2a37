# 004 (Preliminary study on an integrated floating wind turbine + octagonal fishing cage) §2.3,
# docs/physics.md §14.5: four studless chains at 90°, water depth 200 m, fairleads 35 m deep on a
# 62 m radius, anchors on an 891.6 m radius, Ø 0.153 m, 880 m, 447 kg/m in water,
# EA 2.1e6 kN, C_n 2.4, C_t 1.15, C_a 1 (004 Table 4, DNV-OS-E301).
#
# The platform + cage + turbine is a point body (no rotations): its node sits at the fairlead
# depth and all four lines end on it, so each line spans 891.6 - 62 = 829.6 m horizontally and
# 165 m vertically, as between 004's anchor and fairlead. Mass: 004 Table 2 and §2.2/§2.4
# (frame 8,264,815 + bracing 1,304,543 + ballast 27,449,312 + tower 249,718 + rotor 110,000 +
# nacelle 240,000 kg). Displaced volume: 004 §2.2 balances the weight plus the lines' weight in
# water against the buoyancy at the undisplaced position: m / ρ + 4 V_fairlead / (ρ g) with
# V_fairlead = 1,624,971 N from the elastic catenary of the 880 m line. Water-plane: the eight
# outer columns (4 × Ø12 m, 4 × Ø6 m) and the Ø6.5 m central column (004 §2.2): 598.67 m².
#
# Study: benchmarks/mooring_004_length.py (line length 880 / 924 / 968 m under the mean load
# of 004's 18 m/s case; see its docstring).
name: chain_mooring_004
description: 004 four-line chain mooring of the integrated wind turbine + fishing cage
cage: {enabled: false}
water: {depth_m: 200.0}
hydrodynamics: {shielding: none}
solver: {kind: steady, residual_tol_N: 10.0}
output: {snapshots: 0}
moorings:
  centre_m: [0.0, 0.0]  # anchors by radius about the platform centre (not the moving body)
  line_types:
    chain004: {preset: studless_chain, diameter_m: 0.153, submerged_mass_kg_m: 447.0,
               axial_stiffness_N: 2.1e9}
  body:
    position_m: [0.0, 0.0, -35.0]
    mass_kg: 37618388.0
    volume_m3: 37347.283
    waterplane_area_m2: 598.67
    added_mass_coefficient: 0.5
  lines:
    - {name: downwind, line_type: chain004, length_m: 880.0, segments: 40,
       anchor: {radius_m: 829.6, angle_deg: 0.0}, fairlead: {body: true}}
    - {name: side90, line_type: chain004, length_m: 880.0, segments: 40,
       anchor: {radius_m: 829.6, angle_deg: 90.0}, fairlead: {body: true}}
    - {name: upwind, line_type: chain004, length_m: 880.0, segments: 40,
       anchor: {radius_m: 829.6, angle_deg: 180.0}, fairlead: {body: true}}
    - {name: side270, line_type: chain004, length_m: 880.0, segments: 40,
       anchor: {radius_m: 829.6, angle_deg: 270.0}, fairlead: {body: true}}
