# bearing-sim dataset config/datasets/example.yaml --out ds_example
#
# A labelled set of simulated recordings for training and testing fault classifiers: every combination
# of the values listed under design.parameters (a grid), each simulated on its own with its own seed.
# Parameter names are the model's (bearing-sim params lists them, flat or nested); two more:
#   fault           the defect kind: none, outer_race, or any other kind the model has (inner_race, ball)
#   fault.<field>   a field of the chosen kind's defect (fault.width_mm -> defect.width_mm for outer_race,
#                   defect.inner.width_mm for inner_race, ...)
name: example
seed: 2026                      # design seed: every record's own seed derives from it and the record index
records_per_shard: 8            # records per HDF5 shard (shards/shard-00000.h5, ...)
record:
  duration_s: 0.5               # seconds per record
  sample_rate_hz: 20000         # one rate for the whole dataset
base:                           # fixed for every record
  solver.scheme: krogstad_rk4   # the exponential RK4 (about 1.7x faster than rk4, docs/kernel.md)
  noise_stddev: 0.05            # m/s^2 white sensor noise
design:
  kind: grid                    # grid (cartesian product) | random | lhs (Latin hypercube)
  repeats: 1                    # grid: each point this many times, each with its own seed
  parameters:
    fault: [none, outer_race]     # add inner_race, ball: any kind `bearing-sim params` shows as defect.<kind>.enabled
    fault.width_mm: [0.1, 0.3]    # the chosen kind's width (for none: the same healthy point twice, two seeds)
    load_n: [23.0, 42.6]
    speed_rpm: [1200, 1800]
    grease: [LGHP2, LGEV2]
    effects.slip.enabled: [false, true]
