# Parameters of bearing_fleet (wildcard key: any namespace): a drive-end (de) and a fan-end (fe) bearing.
# Per bearing, every simulator parameter of bearing_sensor (config/sensor.yaml) but sample_rate_hz is
# <name>.<parameter> (nested below); a parameter left out takes its default. The launch file
# bearing_fleet.launch.py also gives each bearing's monitor its <name>.bearing preset from this file.
/**:
  ros__parameters:
    # Names of the bearings, comma-separated (bearings:=... on the launch command line overrides it)
    bearings: "de,fe"
    # Output sample rate of every bearing (one stream clock) [Hz]; fixed while running
    sample_rate_hz: 20000.0
    # Accelerometer samples per accel/batch message of each bearing
    samples_per_message: 1000
    de:
      bearing: "6204"
      load_n: 42.6
      speed_rpm: 1800.0
    fe:
      bearing: "6204"
      load_n: 300.0
      speed_rpm: 1800.0
      grease: "LGMT2"
