# planner_node for the pendulum swing-up: replans on every state (20 Hz = 1 / dt).
# The replan schedule is stated here; every other parameter keeps its default
# (i2c_ros/solver/options.py and i2c_ros/ros/parameters.py; `ros2 param describe planner_node NAME`).
planner_node:
  ros__parameters:
    task: pendulum
    horizon: 100
    replan_rate: 20.0
    replan_trigger: state
    iterations_per_replan: 10
    warmup_iterations: 200

# The demo's plant noise is 1e-4 I: ten times below the Table-1 protocol (1e-3 I), ten
# times above the research code's plant (1e-5 I). At 1e-3 the closed loop swings up as
# fast but the task's cost holds the upright only loosely (docs/design.md, "Findings worth
# knowing"; figures in docs/results/README.md, "Closed loop").
simulator_node:
  ros__parameters:
    task: pendulum
    process_noise: 0.0001
    seed: 0
    wait_for_planner: true   # hold the plant until the planner is matched
    command_timeout: 0.5
