# 001 (Zhao et al. 2007) §3, Table 2: the 12 regular-wave cases on the two currents, V1 = 8
# and V2 = 12 cm/s, 24 transient runs of scenes/gravity_cage_1to20_waves.yaml. Table 2's
# periods are read with Fig. 9's axis (the table's row is garbled in the text): H = 20 cm at
# T = 1.2 / 1.4 / 1.6 s, 25 and 30 cm at 1.4 / 1.6 / 1.8 s, 35 cm at 1.6 / 1.8 / 2.0 s (wave
# numbers 1-12 in that order, 001 Figs. 13-16).
#
#   taichi-cage sweep scenes/sweeps/gravity_cage_1to20.yaml --out runs/g20_sweep --workers 1
#
# results.csv: max_anchor_tension_up_left_N / _up_right_N (001's transducers sit at the bottom
# of the upstream lines), max_anchor_tension_N, max/min_collar_pitch_deg, heave and surge.
description: 001 1:20 gravity cage, 12 regular waves x 2 currents (Table 2)
base: ../gravity_cage_1to20_waves.yaml
groups:
  - name: wave01
    set: {waves.height_m: 0.2, waves.period_s: 1.2}
    vary: {current.speed_m_s: [0.08, 0.12]}
  - name: wave02
    set: {waves.height_m: 0.2, waves.period_s: 1.4}
    vary: {current.speed_m_s: [0.08, 0.12]}
  - name: wave03
    set: {waves.height_m: 0.2, waves.period_s: 1.6}
    vary: {current.speed_m_s: [0.08, 0.12]}
  - name: wave04
    set: {waves.height_m: 0.25, waves.period_s: 1.4}
    vary: {current.speed_m_s: [0.08, 0.12]}
  - name: wave05
    set: {waves.height_m: 0.25, waves.period_s: 1.6}
    vary: {current.speed_m_s: [0.08, 0.12]}
  - name: wave06
    set: {waves.height_m: 0.25, waves.period_s: 1.8}
    vary: {current.speed_m_s: [0.08, 0.12]}
  - name: wave07
    set: {waves.height_m: 0.3, waves.period_s: 1.4}
    vary: {current.speed_m_s: [0.08, 0.12]}
  - name: wave08
    set: {waves.height_m: 0.3, waves.period_s: 1.6}
    vary: {current.speed_m_s: [0.08, 0.12]}
  - name: wave09
    set: {waves.height_m: 0.3, waves.period_s: 1.8}
    vary: {current.speed_m_s: [0.08, 0.12]}
  - name: wave10
    set: {waves.height_m: 0.35, waves.period_s: 1.6}
    vary: {current.speed_m_s: [0.08, 0.12]}
  - name: wave11
    set: {waves.height_m: 0.35, waves.period_s: 1.8}
    vary: {current.speed_m_s: [0.08, 0.12]}
  - name: wave12
    set: {waves.height_m: 0.35, waves.period_s: 2.0}
    vary: {current.speed_m_s: [0.08, 0.12]}
