<!-- The UWML leg of docs/conventions.md as MJCF, for the MuJoCo plant-stepping baseline (bench/mujoco_baseline.py).
     Body i's frame is Pinocchio's joint frame J_i at q = 0: placement_i = Tx(a_{i-1}) Rx(alpha_{i-1}) Rz(offset_i)
     of standard D-H with offsets theta = q + (pi/2, 0, -pi/2), a = (0, 0.66, 0.85), alpha = (pi/2, 0, 0).
     Link i's Table 2 inertia is given in D-H frame {i} = J_i Tx(a_i) Rx(alpha_i); expressed in J_i:
     com = (a_i, 0, 0) + Rx(alpha_i) c_i and I = Rx(alpha_i) diag(I) Rx(alpha_i)^T, still diagonal here
     (link 1: diag(0.044, 0.032, 0.039)). No geoms, no contacts, no damping, no armature: the rigid plant
     of paper-sim. Torque enters as qfrc_applied. RK4, 0.1 ms: 10 sub-steps per 1 ms control period. -->
<mujoco model="uwml_leg">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable" constraint="disable" energy="disable"/>
  </option>
  <worldbody>
    <body name="link1" pos="0 0 0" quat="0.7071067811865476 0 0 0.7071067811865476">
      <joint name="j1" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0.017 0.001" mass="10.758" diaginertia="0.044 0.032 0.039"/>
      <body name="link2" pos="0 0 0" quat="0.7071067811865476 0.7071067811865476 0 0">
        <joint name="j2" type="hinge" axis="0 0 1"/>
        <inertial pos="0.506 0 -0.014" mass="19.261" diaginertia="0.135 1.455 1.375"/>
        <body name="link3" pos="0.66 0 0" quat="0.7071067811865476 0 0 -0.7071067811865476">
          <joint name="j3" type="hinge" axis="0 0 1"/>
          <inertial pos="0.459 0 -0.045" mass="10.375" diaginertia="0.138 2.437 2.327"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
