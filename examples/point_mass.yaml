# The point mass of examples/point_mass.py under planner_node and simulator_node.
# Run with examples/ on PYTHONPATH:
#   PYTHONPATH=examples i2c-ros demo --task point_mass:make_task --config examples/point_mass.yaml
#   PYTHONPATH=examples ros2 run i2c_ros planner_node --ros-args --params-file examples/point_mass.yaml
planner_node:
  ros__parameters:
    task: point_mass:make_task
    task_args: "{goal: [1.0, 0.5]}"
    replan_rate: 20.0
    replan_trigger: state
    iterations_per_replan: 10
    warmup_iterations: 100

simulator_node:
  ros__parameters:
    task: point_mass:make_task
    task_args: "{goal: [1.0, 0.5]}"
    process_noise: 0.00001
    seed: 0
    command_timeout: 0.5
