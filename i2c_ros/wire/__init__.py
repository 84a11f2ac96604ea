"""The message contract: names, the wire layout and its decoder, the policy message, stamp rules."""
