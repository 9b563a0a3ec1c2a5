"""The effects the discrepancy search may add to the model, by name (a light module: the CLI's options list
them without importing the search and its simulator)."""

from __future__ import annotations

#: The candidates of the bearing's own physics (the paper's catalogue) ...
PHYSICS_CANDIDATES = ("housing_resonance", "slip", "unbalance", "clearance", "damping", "waviness")
#: ... and what a real machine adds between the bearing and the record (issue 14).
MACHINE_CANDIDATES = ("transfer_path", "background", "machine_lines", "defect_size", "acquisition")
CANDIDATES = PHYSICS_CANDIDATES + MACHINE_CANDIDATES
