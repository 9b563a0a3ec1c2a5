# Generated from the parameter schema (bearing_sim_ros/model/config.py param_specs() + node parameters).
# Regenerate: python -m bearing_sim_ros.nodes.config_files
# Parameters of bearing_sensor (wildcard key: any namespace)
/**:
  ros__parameters:
    # Bearing preset; allowed one of 6203, 6204, 6205, mfpt; fixed while running (restart the node to change)
    bearing: "6204"
    # Radial load applied downward on the housing [N]; allowed [0, 5000] N
    load_n: 42.6
    # Shaft (inner-ring) speed [r/min]; allowed (0, 20000] r/min
    speed_rpm: 1800.0
    # Grease (sets the ball-raceway damping through the grease model); allowed one of LGHP2, LGMT2, LGEV2
    grease: "LGHP2"
    # Bearing operating temperature (grease viscosity) [degC]; allowed [-30, 150] degC
    temperature_c: 40.0
    # Ball-raceway viscous damping coefficient c_b; 0 = from the grease model [N s/m]; allowed [0, 5000] N s/m
    damping_ns_per_m: 0.0
    # Output sampling rate of the accelerometer [Hz]; allowed [1000, 200000] Hz; fixed while running (restart the node to change)
    sample_rate_hz: 20000.0
    # What the other parameters' defaults describe: clean (the paper's model: no machine background, structural path, acquisition filters, noise or slip) or realistic (a real machine's: those added, model/realism.py); explicitly given parameters win. The sensor nodes and bearing-sim simulate start from realistic, the library and the paper's figures from clean; allowed one of clean, realistic; fixed while running (restart the node to change)
    realism: "realistic"
    # White sensor noise standard deviation [m/s^2]; allowed [0, 1000] m/s^2
    noise_stddev: 0.5
    # Random seed of the sensor noise and stochastic effects; allowed [0, 2.14748e+09]; fixed while running (restart the node to change)
    seed: 0
    # Radial clearance: gap between ball and raceways at each ball with concentric rings (R_o - R_i - d; half the diametral clearance) [um]; allowed [0, 100] um; fixed while running (restart the node to change)
    clearance_um: 5.0
    # Axial spring preload (a motor bearing's wave spring; SKF: F = k d, k 0.005-0.01 kN/mm of bore): every ball carries its load; the planar model takes it as the radial interference giving each ball that load (model/preload.py). 0 = none, the paper's bearing [N]; allowed [0, 5000] N; fixed while running (restart the node to change)
    axial_preload_n: 0.0
    # Localised outer-race defect present; fixed while running (restart the node to change)
    defect.enabled: true
    # Defect width in the rolling direction [mm]; allowed (0, 20] mm
    defect.width_mm: 0.2
    # Defect length across the raceway (axial); 0 = across the whole raceway (the paper's 14 mm slot on the 14 mm wide 6204). The model assumes it spans the contact ellipse [mm]; allowed [0, 50] mm; fixed while running (restart the node to change)
    defect.length_mm: 0.0
    # Defect depth (a limit on the ball's drop) [mm]; allowed (0, 10] mm; fixed while running (restart the node to change)
    defect.depth_mm: 1.0
    # Angular position of the defect centre, from +x towards +y (90 = top) [deg]; allowed [0, 360] deg; fixed while running (restart the node to change)
    defect.angle_deg: 90.0
    # Localised inner-race defect present (turns with the shaft); fixed while running (restart the node to change)
    defect.inner.enabled: false
    # Inner-race defect width in the rolling direction [mm]; allowed (0, 20] mm
    defect.inner.width_mm: 0.2
    # Inner-race defect depth (a limit on the ball's drop) [mm]; allowed (0, 10] mm; fixed while running (restart the node to change)
    defect.inner.depth_mm: 1.0
    # Inner-race defect centre at t = 0 in the shaft frame, from +x towards +y (90 = top, the load zone's centre); it then turns with the shaft [deg]; allowed [0, 360] deg; fixed while running (restart the node to change)
    defect.inner.angle_deg: 90.0
    # Localised defect on one ball (strikes both raceways in turn); fixed while running (restart the node to change)
    defect.ball.enabled: false
    # Ball defect width along the ball's rolling circumference [mm]; allowed (0, 20] mm
    defect.ball.width_mm: 0.2
    # Ball defect depth (a limit on the drop) [mm]; allowed (0, 10] mm; fixed while running (restart the node to change)
    defect.ball.depth_mm: 1.0
    # Which ball carries the defect (0 = the first, at angle 0 at t = 0); allowed [0, 63]; fixed while running (restart the node to change)
    defect.ball.index: 0
    # Ball defect's spin phase at t = 0: the angle of the defect from the ball's outward radial direction (0 = facing the outer race, 180 = facing the inner race) [deg]; allowed [0, 360] deg; fixed while running (restart the node to change)
    defect.ball.angle_deg: 0.0
    # Mass of inner ring + shaft share M_in [kg]; allowed (0, 1000] kg; fixed while running (restart the node to change)
    structure.inner_mass_kg: 0.5
    # Mass of outer ring + housing M_out [kg]; allowed (0, 1000] kg; fixed while running (restart the node to change)
    structure.outer_mass_kg: 1.0
    # Shaft stiffness K_s at the bearing (x and y) [N/m]; allowed (0, 1e+12] N/m; fixed while running (restart the node to change)
    structure.shaft_stiffness_n_per_m: 20000000.0
    # Shaft material loss factor (c_s = eta sqrt(K_s M_in)); allowed [0, 2]; fixed while running (restart the node to change)
    structure.shaft_loss_factor: 0.02
    # Optional vertical support stiffness of the housing [N/m]; allowed [0, 1e+12] N/m; fixed while running (restart the node to change)
    structure.housing_stiffness_n_per_m: 0.0
    # Optional vertical support damping of the housing [N s/m]; allowed [0, 1e+09] N s/m; fixed while running (restart the node to change)
    structure.housing_damping_ns_per_m: 0.0
    # Young's modulus of balls and rings [Pa]; allowed [1e+09, 1e+12] Pa; fixed while running (restart the node to change)
    material.youngs_modulus_pa: 208000000000.0
    # Poisson's ratio of balls and rings; allowed [0, 0.5]; fixed while running (restart the node to change)
    material.poisson_ratio: 0.3
    # Density of the balls [kg/m^3]; allowed [100, 30000] kg/m^3; fixed while running (restart the node to change)
    material.density_kg_per_m3: 7850.0
    # Largest RK4 step; the step used is 1 / (sample_rate_hz * ceil(1 / (sample_rate_hz * step_s))) [s]; allowed [1e-08, 0.0001] s; fixed while running (restart the node to change)
    solver.step_s: 5.0e-06
    # Ball-raceway damping acts always (grease film) or only while in contact; allowed one of always, contact; fixed while running (restart the node to change)
    solver.damping_mode: "always"
    # Cut-off of the acquisition's anti-alias low-pass as a fraction of sample_rate_hz; allowed [0.2, 0.48]; fixed while running (restart the node to change)
    solver.antialias_cutoff: 0.4
    # Simulated time discarded after start to let the start transient die out [s]; allowed [0, 10] s; fixed while running (restart the node to change)
    solver.settle_s: 0.05
    # Integrator: rk4 (classical, the reference; step solver.step_s) or an exponential RK4 that integrates each ball's stiff radial damping exactly, krogstad_rk4 (2.5x faster at light loads; its 10 us step is unstable above about 500 N), etd_rk4 or lawson_rk4 (step solver.exp_step_s; docs/kernel.md); allowed one of rk4, etd_rk4, krogstad_rk4, lawson_rk4; fixed while running (restart the node to change)
    solver.scheme: "rk4"
    # Largest step of the exponential schemes (solver.scheme other than rk4); the step used is 1 / (sample_rate_hz * ceil(1 / (sample_rate_hz * exp_step_s))) [s]; allowed [1e-08, 0.001] s; fixed while running (restart the node to change)
    solver.exp_step_s: 1.0e-05
    # Housing / sensor resonance: switched on; fixed while running (restart the node to change)
    effects.housing_resonance.enabled: false
    # Housing / sensor resonance: Natural frequency [Hz]; allowed [500, 9000] Hz; fixed while running (restart the node to change)
    effects.housing_resonance.natural_frequency_hz: 3000.0
    # Housing / sensor resonance: Damping ratio; allowed [0.005, 0.2]; fixed while running (restart the node to change)
    effects.housing_resonance.damping_ratio: 0.03
    # Rolling-element slip: switched on; fixed while running (restart the node to change)
    effects.slip.enabled: true
    # Rolling-element slip: Standard deviation of the random ball-position offset, in % of the angular ball spacing 2 pi / Z [% of ball spacing]; allowed [0.5, 5] % of ball spacing; fixed while running (restart the node to change)
    effects.slip.jitter_percent: 0.7
    # Shaft unbalance: switched on; fixed while running (restart the node to change)
    effects.unbalance.enabled: false
    # Shaft unbalance: Unbalance m e [kg m]; allowed [0.001, 0.01] kg m; fixed while running (restart the node to change)
    effects.unbalance.mass_eccentricity_kg_m: 0.003
    # Radial clearance different from nominal: switched on; fixed while running (restart the node to change)
    effects.clearance.enabled: false
    # Radial clearance different from nominal: Radial clearance (gap each side) [um]; allowed [0.5, 30] um; fixed while running (restart the node to change)
    effects.clearance.clearance_um: 5.0
    # Ball-raceway damping different from the grease model: switched on; fixed while running (restart the node to change)
    effects.damping.enabled: false
    # Ball-raceway damping different from the grease model: Multiplier on the grease-model c_b; allowed [0.2, 5]; fixed while running (restart the node to change)
    effects.damping.factor: 1.0
    # Raceway waviness: switched on; fixed while running (restart the node to change)
    effects.waviness.enabled: false
    # Raceway waviness: Number of lobes n [lobes]; allowed [2, 30] lobes; fixed while running (restart the node to change)
    effects.waviness.order: 10
    # Raceway waviness: Amplitude A [um]; allowed [0.3, 2] um; fixed while running (restart the node to change)
    effects.waviness.amplitude_um: 0.6
    # Transmission-path gain and sensor noise: switched on; fixed while running (restart the node to change)
    effects.transmission.enabled: false
    # Transmission-path gain and sensor noise: Transmission gain; allowed [0.1, 10]; fixed while running (restart the node to change)
    effects.transmission.gain: 1.0
    # Transmission-path gain and sensor noise: Added white noise [m/s^2]; allowed [0, 100] m/s^2; fixed while running (restart the node to change)
    effects.transmission.noise_stddev: 0.0
    # Structural transfer path to the sensor: switched on; fixed while running (restart the node to change)
    effects.transfer_path.enabled: true
    # Structural transfer path to the sensor: Number of structural modes used (1-4) [modes]; allowed [1, 4] modes; fixed while running (restart the node to change)
    effects.transfer_path.n_modes: 2
    # Structural transfer path to the sensor: Mode 1: natural frequency [Hz]; allowed [100, 9500] Hz; fixed while running (restart the node to change)
    effects.transfer_path.mode1_hz: 2400.0
    # Structural transfer path to the sensor: Mode 1: damping ratio; allowed [0.005, 0.3]; fixed while running (restart the node to change)
    effects.transfer_path.mode1_zeta: 0.06
    # Structural transfer path to the sensor: Mode 1: modal gain re the rigid path; allowed [0.1, 100]; fixed while running (restart the node to change)
    effects.transfer_path.mode1_gain: 5.0
    # Structural transfer path to the sensor: Mode 2: natural frequency [Hz]; allowed [100, 9500] Hz; fixed while running (restart the node to change)
    effects.transfer_path.mode2_hz: 6500.0
    # Structural transfer path to the sensor: Mode 2: damping ratio; allowed [0.005, 0.3]; fixed while running (restart the node to change)
    effects.transfer_path.mode2_zeta: 0.05
    # Structural transfer path to the sensor: Mode 2: modal gain re the rigid path; allowed [0.1, 100]; fixed while running (restart the node to change)
    effects.transfer_path.mode2_gain: 2.0
    # Structural transfer path to the sensor: Mode 3: natural frequency [Hz]; allowed [100, 9500] Hz; fixed while running (restart the node to change)
    effects.transfer_path.mode3_hz: 1500.0
    # Structural transfer path to the sensor: Mode 3: damping ratio; allowed [0.005, 0.3]; fixed while running (restart the node to change)
    effects.transfer_path.mode3_zeta: 0.08
    # Structural transfer path to the sensor: Mode 3: modal gain re the rigid path; allowed [0.1, 100]; fixed while running (restart the node to change)
    effects.transfer_path.mode3_gain: 3.0
    # Structural transfer path to the sensor: Mode 4: natural frequency [Hz]; allowed [100, 9500] Hz; fixed while running (restart the node to change)
    effects.transfer_path.mode4_hz: 8000.0
    # Structural transfer path to the sensor: Mode 4: damping ratio; allowed [0.005, 0.3]; fixed while running (restart the node to change)
    effects.transfer_path.mode4_zeta: 0.05
    # Structural transfer path to the sensor: Mode 4: modal gain re the rigid path; allowed [0.1, 100]; fixed while running (restart the node to change)
    effects.transfer_path.mode4_gain: 3.0
    # Machine background vibration: switched on; fixed while running (restart the node to change)
    effects.background.enabled: true
    # Machine background vibration: RMS of the broadband part [m/s^2]; allowed [0, 100] m/s^2; fixed while running (restart the node to change)
    effects.background.broadband_rms: 4.0
    # Machine background vibration: Broadband part: lower corner [Hz]; allowed [1, 2000] Hz; fixed while running (restart the node to change)
    effects.background.low_hz: 300.0
    # Machine background vibration: Broadband part: upper corner [Hz]; allowed [50, 9500] Hz; fixed while running (restart the node to change)
    effects.background.high_hz: 3000.0
    # Machine background vibration: Broadband part: Butterworth order of each edge; allowed [1, 4]; fixed while running (restart the node to change)
    effects.background.order: 1
    # Machine background vibration: Amplitude of the 1x shaft-speed line [m/s^2]; allowed [0, 20] m/s^2; fixed while running (restart the node to change)
    effects.background.shaft_amplitude: 0.3
    # Machine background vibration: Number of shaft-speed harmonics [lines]; allowed [0, 10] lines; fixed while running (restart the node to change)
    effects.background.shaft_harmonics: 3
    # Machine background vibration: Amplitude ratio of each next shaft harmonic; allowed [0.05, 1]; fixed while running (restart the node to change)
    effects.background.shaft_rolloff: 0.5
    # Machine background vibration: Mains (line) frequency of the drive motor [Hz]; allowed [45, 65] Hz; fixed while running (restart the node to change)
    effects.background.mains_hz: 60.0
    # Machine background vibration: Amplitude of the 2x line-frequency line [m/s^2]; allowed [0, 20] m/s^2; fixed while running (restart the node to change)
    effects.background.mains_amplitude: 0.3
    # Machine background vibration: Number of line-frequency harmonics [lines]; allowed [0, 6] lines; fixed while running (restart the node to change)
    effects.background.mains_harmonics: 3
    # Machine background vibration: Other line harmonics re the 2x line; allowed [0, 1]; fixed while running (restart the node to change)
    effects.background.mains_rolloff: 0.3
    # Acquisition high-pass and anti-alias filter: switched on; fixed while running (restart the node to change)
    effects.acquisition.enabled: true
    # Acquisition high-pass and anti-alias filter: Sensor high-pass corner [Hz]; allowed [0.1, 100] Hz; fixed while running (restart the node to change)
    effects.acquisition.highpass_hz: 5.0
    # Acquisition high-pass and anti-alias filter: Sensor high-pass order; allowed [1, 4]; fixed while running (restart the node to change)
    effects.acquisition.highpass_order: 1
    # Acquisition high-pass and anti-alias filter: Anti-alias corner as a fraction of fs [fs]; allowed [0.2, 0.49] fs; fixed while running (restart the node to change)
    effects.acquisition.antialias_fraction: 0.45
    # Acquisition high-pass and anti-alias filter: Anti-alias Butterworth order; allowed [1, 10]; fixed while running (restart the node to change)
    effects.acquisition.antialias_order: 4
    # Defect size different from nominal: switched on; fixed while running (restart the node to change)
    effects.defect_size.enabled: false
    # Defect size different from nominal: Circumferential defect width [mm]; allowed [0.05, 2] mm; fixed while running (restart the node to change)
    effects.defect_size.width_mm: 0.5
    # Rough outer-race defect edges: switched on; fixed while running (restart the node to change)
    effects.defect_edge.enabled: true
    # Rough outer-race defect edges: Coefficient of variation of the width a ball sees from pass to pass [% of the width]; allowed [1, 50] % of the width; fixed while running (restart the node to change)
    effects.defect_edge.width_cv_percent: 10.0
    # Accelerometer samples per accel/batch message (at most 500 messages/s: at least sample_rate_hz / 500); allowed [2, 100000]
    samples_per_message: 1000
    # Frame of the accelerometer (z = measuring axis, up); fixed while running (restart the node to change)
    frame_id: "bearing_accel"
    # hardware_id of the /diagnostics status (empty: bearing_sim followed by the namespace, e.g. bearing_sim/line1/b3); fixed while running (restart the node to change)
    hardware_id: ""
    # Also publish one sensor_msgs/Imu per sample on imu (low rates only)
    publish_imu: false
    # Pace the stream at wall-clock speed (false = as fast as possible); fixed while running (restart the node to change)
    realtime: true
    # A batch published later than this after its last sample's time counts as late [s]; allowed [0, 60] s
    late_tolerance_s: 0.02
    # Largest lag behind the wall clock (realtime): further behind, the stream skips ahead (a marked gap in the sample index, counted in /diagnostics) [s]; allowed [0.01, 3600] s
    max_lag_s: 1.0
    # Start streaming only once accel/batch has this many subscribers (so a recorder gets sample 0); 0 = start at once; allowed [0, 1000]; fixed while running (restart the node to change)
    wait_for_subscribers: 0
    # Start anyway after waiting this long for subscribers [s]; allowed [0, 3600] s; fixed while running (restart the node to change)
    wait_timeout_s: 30.0
    # Period of the /diagnostics status [s]; allowed [0.05, 60] s; fixed while running (restart the node to change)
    diagnostics_period_s: 1.0
    # Scenario file (YAML: load, speed, grease, defect growth over time) the stream follows in real time; empty = none; read-only (README, 'Scenario files'); fixed while running (restart the node to change)
    scenario_file: ""
