# A 4 x 5 grid farm: twenty cages, the pen count of the Maine farm whose grid mooring
# Fredriksson, DeCew, Tsukrov, Swift & Irish modelled against load-cell data, here in 4 rows of
# 5 cells held by a surface buoy at every grid node and 22 chains from its outer nodes (one
# outward from every edge node, two from each corner).
#   taichi-cage run scenes/farm_4x5.yaml --out runs/farm_4x5
# The cage template, grid, buoys, bridles and line types are those of farm_2x4.yaml: after the
# grid mooring practice of Cardia & Lovatelli 2015 (FAO Fisheries and Aquaculture Technical
# Paper 593): grid submerged 6 m, cells about twice the cage diameter, bridles from each collar
# to its cell's corner plates, anchor lines of scope 3. The arrangement in 4 x 5 cells and the
# sizes are the designer's choices for this example (coarse nets: 12 x 3 x 3 virtual meshes per
# cage); benchmarks/farm_scale.py solves it beside the 2 x 4 farm.
name: farm_4x5
description: 4 x 5 grid farm of 12 m cages on 24 m cells, 22 R3 chains in 30 m water

water:
  depth_m: 30.0                    # a seabed for the anchors

current:
  speed_m_s: 0.5                   # towards +x (along the grid's rows)
  direction_deg: 0.0

cage:                              # the template placed in every cell
  diameter_m: 12.0                 # a 38 m circumference cage, the small end of FAO 593's range
  depth_m: 6.0
  meshes_around: 12                # coarse: a multiple of 4 (mirror-symmetric about x and y)
  meshes_deep: 3
  bottom_meshes_radial: 3
  side_ropes: {count: 12}
  upper_rim:
    free: true                     # each cage floats on its own two-pipe HDPE collar
    tubes:
      - {tube_diameter_m: 0.25, circle_diameter_m: 12.2}
      - {tube_diameter_m: 0.25, circle_diameter_m: 13.0}
  lower_rim:
    weight_in_water_N: 4000.0      # sinker tube under the net's lower edge
  bottom_sinkers: {count: 0}

moorings:
  line_types:                      # the farm's line types (moorings.lines stays empty)
    chain22: {preset: studless_chain, diameter_m: 0.022, grade: R3}
    frame_rope: {preset: rope, diameter_m: 0.036, minimum_breaking_load_N: 2.0e5}
    bridle_rope: {preset: rope, diameter_m: 0.024, minimum_breaking_load_N: 1.0e5}

farm:
  grid:
    rows: 4
    columns: 5
    cell_size_m: 24.0              # twice the cage diameter
    frame_depth_m: 6.0
    frame_line_type: frame_rope
  buoys:
    net_buoyancy_N: 18000.0        # a 1.6 m sphere (22 kN displaced)
    diameter_m: 1.6
  bridles:
    length_m: 14.0                 # spans 12.4 m collar to corner
    line_type: bridle_rope
  anchor_lines:
    - {name: n00_south, node: [0, 0], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 270, distance_m: 80.0}}
    - {name: n00_west, node: [0, 0], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 180, distance_m: 80.0}}
    - {name: n01_south, node: [0, 1], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 270, distance_m: 80.0}}
    - {name: n02_south, node: [0, 2], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 270, distance_m: 80.0}}
    - {name: n03_south, node: [0, 3], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 270, distance_m: 80.0}}
    - {name: n04_south, node: [0, 4], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 270, distance_m: 80.0}}
    - {name: n05_south, node: [0, 5], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 270, distance_m: 80.0}}
    - {name: n05_east, node: [0, 5], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 0, distance_m: 80.0}}
    - {name: n10_west, node: [1, 0], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 180, distance_m: 80.0}}
    - {name: n15_east, node: [1, 5], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 0, distance_m: 80.0}}
    - {name: n20_west, node: [2, 0], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 180, distance_m: 80.0}}
    - {name: n25_east, node: [2, 5], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 0, distance_m: 80.0}}
    - {name: n30_west, node: [3, 0], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 180, distance_m: 80.0}}
    - {name: n35_east, node: [3, 5], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 0, distance_m: 80.0}}
    - {name: n40_north, node: [4, 0], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 90, distance_m: 80.0}}
    - {name: n40_west, node: [4, 0], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 180, distance_m: 80.0}}
    - {name: n41_north, node: [4, 1], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 90, distance_m: 80.0}}
    - {name: n42_north, node: [4, 2], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 90, distance_m: 80.0}}
    - {name: n43_north, node: [4, 3], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 90, distance_m: 80.0}}
    - {name: n44_north, node: [4, 4], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 90, distance_m: 80.0}}
    - {name: n45_north, node: [4, 5], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 90, distance_m: 80.0}}
    - {name: n45_east, node: [4, 5], line_type: chain22, scope: 3.0, segments: 10,
       anchor: {angle_deg: 0, distance_m: 80.0}}

solver:
  kind: steady
