"""Discrepancy workflow: where model and measurement disagree, which effect is missing, fitted and checked.

``features`` (gain-invariant features with bootstrap errors), ``search`` (simulation-in-the-loop fits and
evidence-based forward selection), ``conditions`` (operating conditions and input checks), ``report``
(the workflow end to end and its outputs) and ``generator`` (hidden-effect test data, kept apart: the
workflow never imports it).
"""

from .report import DiscrepancyResult, evaluate_holdout, run_discrepancy, write_outputs  # noqa: F401
