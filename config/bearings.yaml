# bearing_sim_ros bearing presets (bearing-sim params --bearings); the source is bearing_sim_ros/model/geometry.py
'6204':
  n_balls: 8
  ball_diameter_mm: 7.938
  pitch_diameter_mm: 34.25
  contact_angle_deg: 0.0
  groove_ratio_inner: 0.52
  groove_ratio_outer: 0.52
  width_mm: 14.0
  derived:
    k_inner_n_per_m1_5: 25890000000.0
    k_outer_n_per_m1_5: 27330000000.0
    k_series_n_per_m1_5: 9403000000.0
    bpfo_per_shaft_hz: 3.07293
    bpfi_per_shaft_hz: 4.92707
    bsf_per_shaft_hz: 2.04146
    ftf_per_shaft_hz: 0.38412
'6205':
  n_balls: 9
  ball_diameter_mm: 7.94
  pitch_diameter_mm: 39.0398
  contact_angle_deg: 0.0
  groove_ratio_inner: 0.52
  groove_ratio_outer: 0.52
  width_mm: 15.0
  derived:
    k_inner_n_per_m1_5: 26000000000.0
    k_outer_n_per_m1_5: 27260000000.0
    k_series_n_per_m1_5: 9410000000.0
    bpfo_per_shaft_hz: 3.58478
    bpfi_per_shaft_hz: 5.41522
    bsf_per_shaft_hz: 2.35672
    ftf_per_shaft_hz: 0.39831
'6203':
  n_balls: 8
  ball_diameter_mm: 6.7462
  pitch_diameter_mm: 28.4988
  contact_angle_deg: 0.0
  groove_ratio_inner: 0.52
  groove_ratio_outer: 0.52
  width_mm: 12.0
  derived:
    k_inner_n_per_m1_5: 23850000000.0
    k_outer_n_per_m1_5: 25210000000.0
    k_series_n_per_m1_5: 8668000000.0
    bpfo_per_shaft_hz: 3.05312
    bpfi_per_shaft_hz: 4.94688
    bsf_per_shaft_hz: 1.99384
    ftf_per_shaft_hz: 0.38164
mfpt:
  n_balls: 8
  ball_diameter_mm: 5.969
  pitch_diameter_mm: 31.623
  contact_angle_deg: 0.0
  groove_ratio_inner: 0.52
  groove_ratio_outer: 0.52
  width_mm: 12.7
  derived:
    k_inner_n_per_m1_5: 22580000000.0
    k_outer_n_per_m1_5: 23600000000.0
    k_series_n_per_m1_5: 8161000000.0
    bpfo_per_shaft_hz: 3.24498
    bpfi_per_shaft_hz: 4.75502
    bsf_per_shaft_hz: 2.55456
    ftf_per_shaft_hz: 0.40562
