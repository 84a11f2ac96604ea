# planner_node for the double-pendulum swing-up (URDF: example-robot-data's
# double_pendulum, through Pinocchio): replans on every state (33.3 Hz = 1 / dt).
# The replan schedule is stated here; every other parameter keeps its default
# (i2c_ros/options.py and i2c_ros/ros/parameters.py; `ros2 param describe planner_node NAME`).
planner_node:
  ros__parameters:
    task: double_pendulum
    horizon: 100
    replan_rate: 33.333333
    replan_trigger: state
    iterations_per_replan: 10
    warmup_iterations: 200

simulator_node:
  ros__parameters:
    task: double_pendulum
    process_noise: 1.0e-6
    seed: 0
    wait_for_planner: true   # hold the plant until the planner is matched
    command_timeout: 0.5
