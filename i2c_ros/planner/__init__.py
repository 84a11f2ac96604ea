"""The receding-horizon planner: warm-started replans of the i2c solver (method section 5)."""
