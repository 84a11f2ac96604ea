"""Approximate inference rules: linearisation, spherical cubature, unscented."""
from i2c_ros.inference.rules import CUBATURE, LINEARIZE, RULES, UNSCENTED, rule_id

__all__ = ['CUBATURE', 'LINEARIZE', 'RULES', 'UNSCENTED', 'rule_id']
