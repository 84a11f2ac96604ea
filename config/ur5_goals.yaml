# Goals for `i2c-ros demo --task ur5_reach --goals config/ur5_goals.yaml --duration 14`:
# the tool0 frame to four places 3.5 s apart, sent on goal_pose (geometry_msgs/PoseStamped)
# in the URDF's root frame. The second and fourth also set the orientation (x, y, z, w):
# the tool pointing down (its z axis along -z), turned by a quarter turn about z between
# them; with an orientation among the goals the demo adds orientation_weight to the task.
# Each entry: {at: SECONDS, position: [x, y, z], orientation: [x, y, z, w], frame_id: ...}
# (orientation optional) or {at: SECONDS, joints: {NAME: VALUE, ...}} (goal_joints).
- {at: 0.0, position: [0.45, 0.20, 0.35]}
- {at: 3.5, position: [0.35, -0.20, 0.40], orientation: [0.7071068, -0.7071068, 0.0, 0.0],
   frame_id: world}
- {at: 7.0, position: [0.50, 0.10, 0.30]}
- {at: 10.5, position: [0.40, 0.20, 0.50], orientation: [1.0, 0.0, 0.0, 0.0], frame_id: world}
