# planner_node for the cartpole swing-up: 25 Hz replanning, commands at 250 Hz (1 / dt).
# The replan schedule is stated here; every other parameter keeps its default
# (i2c_ros/solver/options.py and i2c_ros/ros/parameters.py; `ros2 param describe planner_node NAME`).
planner_node:
  ros__parameters:
    task: cartpole
    horizon: 500
    replan_rate: 25.0
    replan_trigger: timer
    iterations_per_replan: 3
    warmup_iterations: 100

simulator_node:
  ros__parameters:
    task: cartpole
    process_noise: 1.0e-6
    seed: 0
    wait_for_planner: true   # hold the plant until the planner is matched
    command_timeout: 0.5
