# bearing_sim_ros model defaults (bearing-sim params --yaml); names as for --set and ROS parameters
bearing: '6204'
load_n: 42.6
speed_rpm: 1800.0
grease: LGHP2
temperature_c: 40.0
damping_ns_per_m: 0.0
sample_rate_hz: 20000.0
realism: clean
noise_stddev: 0.0
seed: 0
clearance_um: 5.0
axial_preload_n: 0.0
defect:
  enabled: true
  width_mm: 0.2
  length_mm: 0.0
  depth_mm: 1.0
  angle_deg: 90.0
  inner:
    enabled: false
    width_mm: 0.2
    depth_mm: 1.0
    angle_deg: 90.0
  ball:
    enabled: false
    width_mm: 0.2
    depth_mm: 1.0
    index: 0
    angle_deg: 0.0
structure:
  inner_mass_kg: 0.5
  outer_mass_kg: 1.0
  shaft_stiffness_n_per_m: 20000000.0
  shaft_loss_factor: 0.02
  housing_stiffness_n_per_m: 0.0
  housing_damping_ns_per_m: 0.0
material:
  youngs_modulus_pa: 208000000000.0
  poisson_ratio: 0.3
  density_kg_per_m3: 7850.0
solver:
  step_s: 5.0e-06
  damping_mode: always
  antialias_cutoff: 0.4
  settle_s: 0.05
  scheme: rk4
  exp_step_s: 1.0e-05
effects:
  housing_resonance:
    enabled: false
    natural_frequency_hz: 3000.0
    damping_ratio: 0.03
  slip:
    enabled: false
    jitter_percent: 1.0
  unbalance:
    enabled: false
    mass_eccentricity_kg_m: 0.003
  clearance:
    enabled: false
    clearance_um: 5.0
  damping:
    enabled: false
    factor: 1.0
  waviness:
    enabled: false
    order: 10
    amplitude_um: 0.6
  transmission:
    enabled: false
    gain: 1.0
    noise_stddev: 0.0
  transfer_path:
    enabled: false
    n_modes: 2
    mode1_hz: 3000.0
    mode1_zeta: 0.05
    mode1_gain: 10.0
    mode2_hz: 5200.0
    mode2_zeta: 0.04
    mode2_gain: 5.0
    mode3_hz: 1500.0
    mode3_zeta: 0.08
    mode3_gain: 3.0
    mode4_hz: 8000.0
    mode4_zeta: 0.05
    mode4_gain: 3.0
  background:
    enabled: false
    broadband_rms: 0.5
    low_hz: 20.0
    high_hz: 2000.0
    order: 1
    shaft_amplitude: 0.05
    shaft_harmonics: 3
    shaft_rolloff: 0.5
    mains_hz: 60.0
    mains_amplitude: 0.02
    mains_harmonics: 3
    mains_rolloff: 0.3
  acquisition:
    enabled: false
    highpass_hz: 2.0
    highpass_order: 1
    antialias_fraction: 0.45
    antialias_order: 4
  defect_size:
    enabled: false
    width_mm: 0.5
  defect_edge:
    enabled: false
    width_cv_percent: 15.0
