<!-- The cart-pole of i2c_ros.tasks.cartpole (method section 7) as MuJoCo sees it: a cart of
     0.37 kg on a rail along x, a uniform pole of 0.127 kg with its centre 0.3365 m above
     the hinge (half its length; inertia m l^2 / 3 about its centre), theta = 0 upright and
     positive towards +x, g = 9.81, no damping, a force motor on the cart within +-5 N.
     Parameters: i2c_ros.tasks.cartpole.cartpole_params. -->
<mujoco model="cartpole">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="cart">
      <joint name="cart" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="0.37" diaginertia="0.001 0.001 0.001"/>
      <geom type="box" size="0.1 0.05 0.03" mass="0"/>
      <body name="pole">
        <joint name="pole" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0.3365" mass="0.127" diaginertia="0.004793498583333334 0.004793498583333334 1e-7"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.673" size="0.01" mass="0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="cart_motor" joint="cart" gear="1" ctrlrange="-5 5"/>
  </actuator>
</mujoco>
