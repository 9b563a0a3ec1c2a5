# A virtual CWRU rig (issue 14): the bearing model (6205, 0.007 in outer-race defect in the load zone) with the
# measurement chain and machine background fitted to CWRU 12 kHz drive-end record 130 (0 hp, 1796 r/min), output
# in m/s^2 (the record read as g). Fitted by discrepancy/twin.py (log-PSD over 20 Hz - 0.45 fs, octave-weighted,
# plus the record's kurtosis; the number of modes by BIC, threshold 10):
#   python bench/bench_twin.py --loads 50 --widths 0.5 --refine-evals 0 --write-profile config/profiles/cwru_12k_de.yaml
# 3 modes (BIC 1: 1884, 2: 1861, 3: 1815, 4: 1808), log-PSD residual 6.5 dB RMS, 70 % of the bins within 6 dB.
# Nuisances: load 50 N and defect width 0.5 x nominal (0.089 mm) were chosen by the same fit without the
# kurtosis term over loads 50/100/200 N and widths 1/0.5 x nominal; the transmission gain sits at its lower
# bound 0.1: the bearing model is too strong for this record at every load and size tried (reported, not hidden).
# Use: bearing-sim simulate --config config/profiles/cwru_12k_de.yaml --duration 2 --out rig.npz
#      ros2 run bearing_sim_ros bearing_sensor --ros-args --params-file config/profiles/cwru_12k_de.yaml
/**:
  ros__parameters:
    # the chain below is the whole measurement chain: start from the clean model, not the sensor's realistic one
    realism: clean
    bearing: '6205'
    sample_rate_hz: 12000.0
    defect.width_mm: 0.178
    defect.depth_mm: 0.279
    defect.angle_deg: 90.0
    solver.antialias_cutoff: 0.47
    speed_rpm: 1796.0
    load_n: 50.0
    noise_stddev: 0.370863
    effects.defect_size.enabled: true
    effects.defect_size.width_mm: 0.089
    effects.transmission.enabled: true
    effects.transmission.gain: 0.1
    effects.transfer_path.enabled: true
    effects.transfer_path.n_modes: 3
    effects.background.enabled: true
    effects.background.broadband_rms: 0.170152
    effects.background.low_hz: 20.0
    effects.background.high_hz: 5760.0
    effects.background.order: 2
    effects.acquisition.enabled: true
    effects.acquisition.highpass_hz: 1.0
    effects.acquisition.highpass_order: 1
    effects.acquisition.antialias_fraction: 0.47
    effects.acquisition.antialias_order: 8
    effects.transfer_path.mode1_hz: 653.144113
    effects.transfer_path.mode1_zeta: 0.089003
    effects.transfer_path.mode1_gain: 10.57362
    effects.transfer_path.mode2_hz: 3394.311927
    effects.transfer_path.mode2_zeta: 0.037305
    effects.transfer_path.mode2_gain: 57.306884
    effects.transfer_path.mode3_hz: 5176.191558
    effects.transfer_path.mode3_zeta: 0.015807
    effects.transfer_path.mode3_gain: 14.127948
    effects.background.mains_hz: 60.0
    effects.background.mains_amplitude: 0.021329
    effects.background.mains_harmonics: 3
    effects.background.mains_rolloff: 0.167315
    effects.background.shaft_amplitude: 0.00977
    effects.background.shaft_harmonics: 3
    effects.background.shaft_rolloff: 0.628533
