<!-- The pendulum of i2c_ros.tasks.pendulum (method section 7) as MuJoCo sees it: a uniform
     rod of mass 1 kg and length 1 m on a hinge at one end (inertia m l^2 / 3 about the
     hinge), theta = 0 upright, g = 9.80665, viscous damping 0.01 1/s on the angular
     acceleration (a joint damping of 0.01 m l^2 / 3 N m s), a torque motor within +-2 N m.
     Parameters: i2c_ros.tasks.pendulum.pendulum_params. -->
<mujoco model="pendulum">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.80665" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="rod">
      <joint name="pendulum" type="hinge" axis="0 1 0" damping="0.0033333333333333335"/>
      <inertial pos="0 0 0.5" mass="1" diaginertia="0.08333333333333333 0.08333333333333333 1e-6"/>
      <geom type="capsule" fromto="0 0 0 0 0 1" size="0.02" mass="0"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="pendulum_motor" joint="pendulum" gear="1" ctrlrange="-2 2"/>
  </actuator>
</mujoco>
