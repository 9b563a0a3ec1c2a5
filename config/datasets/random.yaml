# bearing-sim dataset config/datasets/random.yaml --out ds_random
# A Latin-hypercube design (kind: lhs; kind: random draws each record independently): per parameter
# {uniform: [low, high]}, {log_uniform: [low, high]} or {choice: [a, b, ...]} (a plain list is a choice too).
name: random
seed: 7
records_per_shard: 16
record: {duration_s: 0.5, sample_rate_hz: 20000}
base:
  solver.scheme: krogstad_rk4
design:
  kind: lhs
  records: 64
  parameters:
    fault: {choice: [none, outer_race]}
    fault.width_mm: {uniform: [0.05, 0.5]}
    load_n: {uniform: [20.0, 60.0]}
    speed_rpm: {log_uniform: [900.0, 2700.0]}
    grease: {choice: [LGHP2, LGMT2, LGEV2]}
    temperature_c: {uniform: [20.0, 70.0]}
    effects.housing_resonance.enabled: [false, true]
    effects.housing_resonance.natural_frequency_hz: {log_uniform: [2000.0, 6000.0]}
    noise_stddev: {uniform: [0.0, 0.2]}
