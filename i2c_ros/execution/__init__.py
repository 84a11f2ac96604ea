"""The policy executed at the plant from a policy message (method section 4)."""
