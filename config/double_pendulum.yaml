# planner_node for the double-pendulum swing-up (URDF: example-robot-data's
# double_pendulum, through Pinocchio): replans on every state (33.3 Hz = 1 / dt).
# The replan schedule is stated here; every other parameter keeps its default
# (i2c_ros/solver/options.py and i2c_ros/ros/parameters.py; `ros2 param describe planner_node NAME`).
planner_node:
  ros__parameters:
    task: double_pendulum
    horizon: 100
    replan_rate: 33.333333
    replan_trigger: state
    iterations_per_replan: 10
    warmup_iterations: 200
    # The time-varying linear-Gaussian controller executes the plan, not the expert
    # controller: outside the expert gate (a replan 2 steps late, commands 2-15 ms into a
    # 30 ms step) the expert falls back to open-loop inputs, which drop or spin these light
    # links. `i2c-ros demo --task double_pendulum`, 2 cores under load 2-3.5: upright in 6
    # of 8 runs with the expert controller, 8 of 8 with this one (docs/results/robots.md).
    expert_execution: false

simulator_node:
  ros__parameters:
    task: double_pendulum
    process_noise: 1.0e-6
    seed: 0
    wait_for_planner: true   # hold the plant until the planner is matched
    command_timeout: 0.5
