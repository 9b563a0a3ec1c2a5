# A compressed-time outer-race defect growth for demonstrations and tests: 0.01 mm -> 0.4 mm in 12 s
# (linear law), at the paper's defaults. With the monitor's amplitude thresholds
# (warn_amplitude 5, error_amplitude 100 (m/s^2)^2, band 2-8 kHz) its /diagnostics go OK -> WARN -> ERROR.
description: outer-race spall growing from 0.01 mm to 0.4 mm in 12 s (compressed time)
duration_s: 12
defect_growth: {location: outer, law: linear, w0_mm: 0.01, w_max_mm: 0.4, tau_s: 12}
