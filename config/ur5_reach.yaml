# planner_node for the UR5 reach (URDF: example-robot-data's ur5, through Pinocchio): the
# tool0 frame to a Cartesian target, held under gravity; 20 Hz replanning with
# linearisation (Pinocchio-exact Jacobians), commands at 50 Hz (1 / dt); each replan
# solves from the state one step ahead (predict_ahead), where its first command will go.
# The replan schedule is stated here; every other parameter keeps its default
# (i2c_ros/solver/options.py and i2c_ros/ros/parameters.py; `ros2 param describe planner_node NAME`).
planner_node:
  ros__parameters:
    task: ur5_reach
    horizon: 50
    inference: linearize
    replan_rate: 20.0
    replan_trigger: timer
    iterations_per_replan: 3
    warmup_iterations: 100
    predict_ahead: true
    start_output: hold       # until the first plan (~0.3 s cold) the arm is held, not let fall

simulator_node:
  ros__parameters:
    task: ur5_reach
    process_noise: 1.0e-6
    seed: 0
    wait_for_planner: true   # hold the plant until the planner is matched
    command_timeout: 0.5
