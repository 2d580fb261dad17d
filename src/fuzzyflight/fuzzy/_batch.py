"""Batched evaluation (placeholder replaced below)."""
from ._mamdani import evaluate as evaluate_batch  # noqa: F401
