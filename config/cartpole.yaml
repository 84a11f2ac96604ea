# planner_node for the cartpole swing-up: 25 Hz replanning, commands at 250 Hz (1 / dt).
planner_node:
  ros__parameters:
    task: cartpole
    horizon: 500
    replan_rate: 25.0
    replan_trigger: timer
    iterations_per_replan: 3
    warmup_iterations: 100
    inference: cubature
    mode: expert
    gate: soft
    certainty_equivalent: true
    alpha_adaptive: true
    alpha_damping: 0.95
    alpha_max: 1.0
    refresh_input_cov: true
    gate_probability: 0.95
    expert_execution: true
    state_timeout: 0.5
    max_state_age: 1.0

simulator_node:
  ros__parameters:
    task: cartpole
    process_noise: 1.0e-6
    seed: 0
    real_time: true
    command_timeout: 0.5
