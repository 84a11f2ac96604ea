"""Evaluation: rollouts, the protocol of method section 8, the iLQR peer and the benchmarks.

Each figure comes with the machine it was measured on (:mod:`.machine`).
"""
