# A realistic virtual sensor (issue 14): the default sensor (6204, 1800 r/min, 42.6 N, 20 kHz, 0.2 mm outer-race
# defect) plus what a real machine and its measurement chain add. Its figures in bench/bench_realism.py (envelope
# SNR, impact amplitude and interval spread, comb depth, spectral flatness, kurtosis, crest factor) fall inside the
# range of the real recordings in ../shared/data (CWRU 130/132/197/144, MFPT outer race 25 lbf); the table is in
# the README. The clean paper model is the default: leave this file out (or set the *.enabled lines false).
# Use: bearing-sim simulate --config config/profiles/realistic.yaml ...
#      ros2 run bearing_sim_ros bearing_sensor --ros-args --params-file config/profiles/realistic.yaml
/**:
  ros__parameters:
    # sensor noise (electrical, white)
    noise_stddev: 0.5
    # cage slip: ball-position jitter, 0.7 % of the ball spacing (impact intervals jitter)
    effects.slip.enabled: true
    effects.slip.jitter_percent: 0.7
    # the machine's own vibration: broadband 300-3000 Hz, 9 m/s^2 RMS; shaft harmonics; 60 Hz mains lines
    effects.background.enabled: true
    effects.background.broadband_rms: 9.0
    effects.background.low_hz: 300.0
    effects.background.high_hz: 3000.0
    effects.background.order: 1
    effects.background.shaft_amplitude: 0.3
    effects.background.shaft_harmonics: 3
    effects.background.shaft_rolloff: 0.5
    effects.background.mains_hz: 60.0
    effects.background.mains_amplitude: 0.3
    effects.background.mains_harmonics: 3
    effects.background.mains_rolloff: 0.3
    # structural transfer path: two housing / mount modes
    effects.transfer_path.enabled: true
    effects.transfer_path.n_modes: 2
    effects.transfer_path.mode1_hz: 2400.0
    effects.transfer_path.mode1_zeta: 0.06
    effects.transfer_path.mode1_gain: 5.0
    effects.transfer_path.mode2_hz: 6500.0
    effects.transfer_path.mode2_zeta: 0.05
    effects.transfer_path.mode2_gain: 2.0
    # acquisition: ICP high-pass 5 Hz (1st order), anti-alias Butterworth 4th order at 0.45 fs
    effects.acquisition.enabled: true
    effects.acquisition.highpass_hz: 5.0
    effects.acquisition.highpass_order: 1
    effects.acquisition.antialias_fraction: 0.45
    effects.acquisition.antialias_order: 4
