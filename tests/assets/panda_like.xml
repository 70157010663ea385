<!-- A Franka-Panda-like arm (written by build_test_arms.py) -->
<mujoco model="panda_like">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast" cone="elliptic" impratio="10"/>
  <default>
    <default class="arm">
      <joint axis="0 0 1" armature="0.1" damping="1"/>
    </default>
    <default class="collision">
      <geom group="3" contype="1" conaffinity="0"/>
    </default>
    <default class="visual">
      <geom group="2" contype="0" conaffinity="0" rgba="0.85 0.85 0.9 1"/>
    </default>
  </default>
  <worldbody>
    <body name="base">
      <geom class="collision" type="cylinder" size="0.09 0.05" pos="0 0 0.05"/><geom class="visual" type="cylinder" size="0.09 0.05" pos="0 0 0.05"/>
      
<body name="link1" pos="0 -0 0.333" quat="1 0 0 0" gravcomp="1">
  <inertial pos="0 -0 0" mass="4.97"
            diaginertia="0.01988 0.01988 0.00994"/>
  <joint name="joint1" class="arm"
         range="-2.897247 2.897247"/>
  <geom class="collision" type="capsule" size="0.075" fromto="0 0 -0.075 0 0 0.075"/><geom class="visual" type="capsule" size="0.075" fromto="0 0 -0.075 0 0 0.075"/>
<body name="link2" pos="0 -0 0" quat="0.7071067812 -0.7071067812 0 0" gravcomp="1">
  <inertial pos="0 -0.158 9.674709713e-18" mass="0.65"
            diaginertia="0.0026 0.0026 0.0013"/>
  <joint name="joint2" class="arm"
         range="-1.762783 1.762783"/>
  <geom class="collision" type="capsule" size="0.07" fromto="0 0 -0.07 0 0 0.07"/><geom class="visual" type="capsule" size="0.07" fromto="0 0 -0.07 0 0 0.07"/><geom class="collision" type="capsule" size="0.063" fromto="0 0 0 0 -0.316 1.934941943e-17"/><geom class="visual" type="capsule" size="0.063" fromto="0 0 0 0 -0.316 1.934941943e-17"/>
<body name="link3" pos="0 -0.316 1.934941943e-17" quat="0.7071067812 0.7071067812 0 0" gravcomp="1">
  <inertial pos="0.04125 0 0" mass="3.23"
            diaginertia="0.01292 0.01292 0.00646"/>
  <joint name="joint3" class="arm"
         range="-2.897247 2.897247"/>
  <geom class="collision" type="capsule" size="0.065" fromto="0 0 -0.065 0 0 0.065"/><geom class="visual" type="capsule" size="0.065" fromto="0 0 -0.065 0 0 0.065"/><geom class="collision" type="capsule" size="0.0585" fromto="0 0 0 0.0825 0 0"/><geom class="visual" type="capsule" size="0.0585" fromto="0 0 0 0.0825 0 0"/>
<body name="link4" pos="0.0825 0 0" quat="0.7071067812 0.7071067812 0 0" gravcomp="1">
  <inertial pos="-0.04125 0.192 1.175660927e-17" mass="3.59"
            diaginertia="0.01436 0.01436 0.00718"/>
  <joint name="joint4" class="arm"
         range="-3.071779 -0.069813"/>
  <geom class="collision" type="capsule" size="0.065" fromto="0 0 -0.065 0 0 0.065"/><geom class="visual" type="capsule" size="0.065" fromto="0 0 -0.065 0 0 0.065"/><geom class="collision" type="capsule" size="0.0585" fromto="0 0 0 -0.0825 0.384 2.351321854e-17"/><geom class="visual" type="capsule" size="0.0585" fromto="0 0 0 -0.0825 0.384 2.351321854e-17"/>
<body name="link5" pos="-0.0825 0.384 2.351321854e-17" quat="0.7071067812 -0.7071067812 0 0" gravcomp="1">
  <inertial pos="0 0 0" mass="1.23"
            diaginertia="0.00492 0.00492 0.00246"/>
  <joint name="joint5" class="arm"
         range="-2.897247 2.897247"/>
  <geom class="collision" type="capsule" size="0.06" fromto="0 0 -0.06 0 0 0.06"/><geom class="visual" type="capsule" size="0.06" fromto="0 0 -0.06 0 0 0.06"/>
<body name="link6" pos="0 0 0" quat="0.7071067812 0.7071067812 0 0" gravcomp="1">
  <inertial pos="0.044 0 0" mass="1.67"
            diaginertia="0.00668 0.00668 0.00334"/>
  <joint name="joint6" class="arm"
         range="-0.017453 3.752458"/>
  <geom class="collision" type="capsule" size="0.055" fromto="0 0 -0.055 0 0 0.055"/><geom class="visual" type="capsule" size="0.055" fromto="0 0 -0.055 0 0 0.055"/><geom class="collision" type="capsule" size="0.0495" fromto="0 0 0 0.088 0 0"/><geom class="visual" type="capsule" size="0.0495" fromto="0 0 0 0.088 0 0"/>
<body name="link7" pos="0.088 0 0" quat="0.7071067812 0.7071067812 0 0" gravcomp="1">
  <inertial pos="0 0 0.0535" mass="0.74"
            diaginertia="0.00296 0.00296 0.00148"/>
  <joint name="joint7" class="arm"
         range="-2.897247 2.897247"/>
  <geom class="collision" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05"/><geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05"/><geom class="collision" type="capsule" size="0.045" fromto="0 0 0 0 0 0.107"/><geom class="visual" type="capsule" size="0.045" fromto="0 0 0 0 0 0.107"/>
<body name="flange" pos="0 0 0.107">
    <body name="hand" quat="0.9238795325 0 0 -0.3826834324">
      <inertial pos="0 0 0.03" mass="0.73" diaginertia="0.001 0.0025 0.0017"/>
      <geom class="collision" type="box" size="0.03 0.1 0.028" pos="0 0 0.03"/><geom class="visual" type="box" size="0.03 0.1 0.028" pos="0 0 0.03"/>
      <site name="tcp" pos="0 0 0.1034" size="0.005" group="4"/>
      
      <body name="left_finger" pos="0 0 0.0584">
        <joint name="finger_joint1" type="slide" axis="0 1 0" range="0 0.04"
               armature="0.01" damping="10"/>
        <inertial pos="0 0 0.03" mass="0.015" diaginertia="1e-5 1e-5 1e-5"/>
        <geom class="collision" type="box" size="0.011 0.006 0.022" pos="0 0.006 0.027" friction="1.5 0.02 0.002" condim="4"/><geom class="visual" type="box" size="0.011 0.006 0.022" pos="0 0.006 0.027"/>
        <geom class="collision" type="box" size="0.011 0.012 0.009" pos="0 0.018 0.006"/><geom class="visual" type="box" size="0.011 0.012 0.009" pos="0 0.018 0.006"/>
      </body>
      
      <body name="right_finger" pos="0 0 0.0584">
        <joint name="finger_joint2" type="slide" axis="0 -1 0" range="0 0.04"
               armature="0.01" damping="10"/>
        <inertial pos="0 0 0.03" mass="0.015" diaginertia="1e-5 1e-5 1e-5"/>
        <geom class="collision" type="box" size="0.011 0.006 0.022" pos="0 -0.006 0.027" friction="1.5 0.02 0.002" condim="4"/><geom class="visual" type="box" size="0.011 0.006 0.022" pos="0 -0.006 0.027"/>
        <geom class="collision" type="box" size="0.011 0.012 0.009" pos="0 -0.018 0.006"/><geom class="visual" type="box" size="0.011 0.012 0.009" pos="0 -0.018 0.006"/>
      </body>
    </body></body></body></body></body></body></body></body></body>
    </body>
  </worldbody>
  <actuator>
    <position name="joint1" joint="joint1" kp="4500" kv="450.0" ctrlrange="-2.897247 2.897247" forcerange="-87 87"/>
    <position name="joint2" joint="joint2" kp="4500" kv="450.0" ctrlrange="-1.762783 1.762783" forcerange="-87 87"/>
    <position name="joint3" joint="joint3" kp="3500" kv="350.0" ctrlrange="-2.897247 2.897247" forcerange="-87 87"/>
    <position name="joint4" joint="joint4" kp="3500" kv="350.0" ctrlrange="-3.071779 -0.069813" forcerange="-87 87"/>
    <position name="joint5" joint="joint5" kp="2000" kv="200.0" ctrlrange="-2.897247 2.897247" forcerange="-12 12"/>
    <position name="joint6" joint="joint6" kp="2000" kv="200.0" ctrlrange="-0.017453 3.752458" forcerange="-12 12"/>
    <position name="joint7" joint="joint7" kp="2000" kv="200.0" ctrlrange="-2.897247 2.897247" forcerange="-12 12"/>
    <position name="finger1" joint="finger_joint1" kp="1000" kv="30" ctrlrange="0 0.04" forcerange="-40 40"/>
    <position name="finger2" joint="finger_joint2" kp="1000" kv="30" ctrlrange="0 0.04" forcerange="-40 40"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 -0.7853981634 0 -2.35619449 0 1.570796327 0.7853981634 0.04 0.04" ctrl="0 -0.7853981634 0 -2.35619449 0 1.570796327 0.7853981634 0.04 0.04"/>
  </keyframe>
</mujoco>
