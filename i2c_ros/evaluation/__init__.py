"""Evaluation: rollouts on the stochastic plant and the paper's protocol (section 8)."""
