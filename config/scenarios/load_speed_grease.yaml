# bearing-sim simulate --scenario config/scenarios/load_speed_grease.yaml --out run.npz
# Two hours of a 6204 on the paper's defaults: run-in at a light load, a load step, a slow speed ramp
# and a re-greasing with a thicker grease, while the outer-race spall grows (format: README, "Scenario files").
description: run-in, load step, speed ramp, re-greasing, growing outer-race spall
duration_s: 7200
chunk_s: 0.1
keyframes:
  - {t_s: 0,    load_n: 42.6, speed_rpm: 1800, grease: LGHP2}
  - {t_s: 1800, load_n: 200}                      # step to 200 N at 30 min
  - {t_s: 3600, speed_rpm: 1200, ramp: linear}    # 1800 -> 1200 r/min over the first hour
  - {t_s: 5400, grease: LGEV2}                    # re-greased with LGEV 2 at 90 min
  - {t_s: 7200, load_n: 42.6, ramp: linear}       # load back down over the last 30 min
defect_growth: {location: outer, law: exponential, w0_mm: 0.05, w_max_mm: 0.5, tau_s: 3600}
