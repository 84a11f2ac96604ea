# planner_node for the UR5 reach past a tightened shoulder-lift limit (ur5_reach_limited:
# the joint-limit features with limit_confidence 0.95; docs/results/limits.md): the UR5
# reach's schedule (20 Hz, linearisation, 3 iterations per replan), each replan's
# posterior setting the chance margins of the next. predict_ahead is off: with it the arm
# left its plan and missed the reach in the offline closed loop (scripts/limits-loop.py).
planner_node:
  ros__parameters:
    task: ur5_reach_limited
    horizon: 50
    inference: linearize
    replan_rate: 20.0
    replan_trigger: timer
    iterations_per_replan: 3
    warmup_iterations: 100
    predict_ahead: false
    start_output: hold       # until the first plan (~0.3 s cold) the arm is held, not let fall

simulator_node:
  ros__parameters:
    task: ur5_reach_limited
    process_noise: 1.0e-6
    seed: 0
    wait_for_planner: true   # hold the plant until the planner is matched
    command_timeout: 0.5
