<!-- A small spatial arm for MJCF tasks (i2c_ros.tasks.robots.mjcf; the mjcf_arm_reach
     task): a base turning about the vertical (base_yaw), a shoulder and an elbow pitching
     about y, links of 0.3 m and 0.25 m, a torque motor on each joint. The defaults class
     "arm" gives every joint its damping, armature and friction (the elbow overrides its
     damping); the motors' limits come three ways as MJCF writes them: ctrlrange (4 N m),
     ctrlrange times gear (12 N m), forcerange below ctrlrange (6 N m). Contacts are off:
     the planner has none. -->
<mujoco model="arm3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <default>
    <default class="arm">
      <joint type="hinge" damping="0.05" armature="0.01" frictionloss="0.02"/>
      <geom type="capsule" size="0.025" contype="0" conaffinity="0" mass="0"/>
    </default>
  </default>
  <worldbody>
    <body name="base" pos="0 0 0.1" childclass="arm">
      <joint name="base_yaw" axis="0 0 1" range="-3 3"/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="0.004 0.004 0.003"/>
      <geom fromto="0 0 -0.1 0 0 0"/>
      <body name="upper_arm">
        <joint name="shoulder" axis="0 1 0" range="-2.5 2.5"/>
        <inertial pos="0 0 0.15" mass="0.8" diaginertia="0.007 0.007 0.0004"/>
        <geom fromto="0 0 0 0 0 0.3"/>
        <body name="forearm" pos="0 0 0.3">
          <joint name="elbow" axis="0 1 0" range="-2.6 2.6" damping="0.03"/>
          <inertial pos="0 0 0.125" mass="0.5" diaginertia="0.003 0.003 0.0002"/>
          <geom fromto="0 0 0 0 0 0.25"/>
          <site name="tip" pos="0 0 0.25"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="base_yaw_motor" joint="base_yaw" ctrlrange="-4 4"/>
    <motor name="shoulder_motor" joint="shoulder" gear="10" ctrlrange="-1.2 1.2"/>
    <motor name="elbow_motor" joint="elbow" ctrlrange="-10 10" forcerange="-6 6"/>
  </actuator>
</mujoco>
