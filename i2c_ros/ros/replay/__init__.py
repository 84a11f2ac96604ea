"""Replay of MCAP bags over ROS: publishing a bag and re-planning it."""
