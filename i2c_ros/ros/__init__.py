"""ROS 2 glue: the planner and simulator nodes, parameters, messages and the recorder."""
