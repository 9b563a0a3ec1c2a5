"""Workflows that run the simulator: calibration, paper study, datasets (the discrepancy search stays in
discrepancy/)."""
