"""Physics engines as plants: the task's robot in MuJoCo (optional extra ``mujoco``).

:func:`~i2c_ros.engines.mujoco_plant.mujoco_plant` builds a
:class:`~i2c_ros.engines.mujoco_plant.MujocoPlant` from a task: URDF tasks from their
URDF (:mod:`.urdf_model`), the pendulum and cart-pole from the MJCF files shipped in
``models/`` (:mod:`.toys`). :func:`~i2c_ros.engines.agreement.one_step_error` measures
how far the planner's model is from the engine. Nothing here imports MuJoCo at import
time (:mod:`.mujoco_import`).
"""
