# The 2 x 4 farm (scenes/farm_2x4.yaml) in its current from every direction, 0 to 345 degrees
# by 15 (24 steady runs; docs/scenes.md, farm). Each anchor line's tension against the
# direction is in results.csv (fairlead_tension_<line>_N, max_tension_<line>_N), each line's
# worst direction in worst_cases.csv; `plot` draws each line's tension against the direction:
#   taichi-cage sweep scenes/sweeps/farm_directions.yaml --out runs/farm_directions --workers 2
#   taichi-cage plot runs/farm_directions
description: 2 x 4 farm, current direction 0-345 degrees by 15
base: ../farm_2x4.yaml
groups:
  - name: directions
    set: {output.snapshots: 0}
    vary:
      current.direction_deg: [0, 15, 30, 45, 60, 75, 90, 105, 120, 135, 150, 165, 180, 195,
                              210, 225, 240, 255, 270, 285, 300, 315, 330, 345]
