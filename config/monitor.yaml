# Generated from the parameter schema (bearing_sim_ros/model/config.py param_specs() + node parameters).
# Regenerate: python -m bearing_sim_ros.nodes.config_files
# Parameters of bearing_monitor (wildcard key: any namespace)
/**:
  ros__parameters:
    # Bearing preset being monitored (geometry for the fault frequencies); allowed one of 6203, 6204, 6205, mfpt
    bearing: "6204"
    # Shaft speed used until a tachometer (speed) message arrives [r/min]; allowed (0, 20000] r/min
    speed_rpm: 1800.0
    # Analysis window length [s]; allowed [0.05, 60] s
    window_s: 1.0
    # How the demodulation band is chosen: kurtogram (fast kurtogram, Antoni 2007), resonance (around the dominant structural resonance, where the lubricant's damping shapes the envelope), fixed (band_low_hz to band_high_hz); allowed one of kurtogram, resonance, fixed
    band_mode: "kurtogram"
    # Lower edge of the demodulation band with band_mode fixed [Hz]; allowed [0, 1e+06] Hz
    band_low_hz: 0.0
    # Upper edge of the demodulation band with band_mode fixed [Hz]; allowed [0, 1e+06] Hz
    band_high_hz: 0.0
    # Fault-line harmonics evaluated; allowed [1, 20]; fixed while running (restart the node to change)
    n_harmonics: 3
    # Rate of analysis results [Hz]; allowed [0.05, 50] Hz; fixed while running (restart the node to change)
    publish_rate_hz: 2.0
    # WARN when the decided fault's line SNR reaches this [dB]; allowed [-100, 200] dB
    warn_snr_db: 6.0
    # ERROR when the decided fault's line SNR reaches this [dB]; allowed [-100, 200] dB
    error_snr_db: 12.0
    # WARN when the decided fault's first-harmonic envelope amplitude reaches this (0 = off) [(m/s^2)^2]; allowed [0, 1e+06] (m/s^2)^2
    warn_amplitude: 0.0
    # ERROR when the decided fault's first-harmonic envelope amplitude reaches this (0 = off) [(m/s^2)^2]; allowed [0, 1e+06] (m/s^2)^2
    error_amplitude: 0.0
    # STALE when no batch arrived for this long [s]; allowed [0.1, 3600] s
    stale_timeout_s: 2.0
    # STALE when the analysed window's last sample is older than this (node clock minus the sample's stamp; a stream far behind after CPU starvation); 0 = never [s]; allowed [0, 86400] s
    max_data_age_s: 5.0
    # accel/batch subscription depth (best effort, KEEP_LAST); allowed [1, 10000]; fixed while running (restart the node to change)
    queue_depth: 100
    # hardware_id of the /diagnostics status (empty: bearing_sim followed by the node's namespace, e.g. bearing_sim/line1/b3, so that each bearing's status is distinct); fixed while running (restart the node to change)
    hardware_id: ""
