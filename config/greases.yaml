# bearing_sim_ros greases (bearing-sim params --greases); the source is bearing_sim_ros/model/grease.py; c_b at 40 degC
LGHP2:
  title: SKF LGHP 2
  nu40_mm2_s: 96.0
  nu100_mm2_s: 10.5
  c_b_ns_per_m:
    23N_1200rpm: 233.35
    23N_1800rpm: 210.85
    42.6N_1200rpm: 212.48
    42.6N_1800rpm: 192.0
LGMT2:
  title: SKF LGMT 2
  nu40_mm2_s: 110.0
  nu100_mm2_s: 11.0
  c_b_ns_per_m:
    23N_1200rpm: 243.07
    23N_1800rpm: 219.64
    42.6N_1200rpm: 221.34
    42.6N_1800rpm: 200.0
LGEV2:
  title: SKF LGEV 2
  nu40_mm2_s: 1020.0
  nu100_mm2_s: 58.0
  c_b_ns_per_m:
    23N_1200rpm: 474.13
    23N_1800rpm: 428.43
    42.6N_1200rpm: 431.73
    42.6N_1800rpm: 390.11
