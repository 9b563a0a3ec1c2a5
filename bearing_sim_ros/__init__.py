"""bearing_sim_ros: a virtual defective-bearing vibration sensor.

Sub-packages:
- :mod:`bearing_sim_ros.model`: the bearing dynamics (geometry, Hertz contact, defect, grease, RK4 kernel,
  streaming simulator, optional effects). Plain Python + numpy + numba, no ROS.
- :mod:`bearing_sim_ros.analysis`: envelope spectra, kurtogram, fault bands, damping-ratio estimation.
- :mod:`bearing_sim_ros.io`: readers and writers (.mat, .npz, .csv, MCAP / rosbag2).
- :mod:`bearing_sim_ros.discrepancy`: the model-discrepancy workflow.
- :mod:`bearing_sim_ros.nodes`: thin ROS 2 adapters.
- :mod:`bearing_sim_ros.cli`: the ``bearing-sim`` command.
"""

__version__ = "0.1.0"
