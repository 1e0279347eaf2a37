# The 002 cage without egg net at the paper's five speeds (002 eq. 21, Fig. 11a).
description: 002 cage only, 0.2-0.6 m/s
base: ../tuna_cage.yaml
groups:
  - name: cage_only
    vary:
      current.speed_m_s: [0.2, 0.3, 0.4, 0.5, 0.6]
