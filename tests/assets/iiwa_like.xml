<!-- A KUKA-iiwa-14-like arm (written by build_test_arms.py) -->
<mujoco model="iiwa_like">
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
      
<body name="link1" pos="0 -0 0.36" quat="1 0 0 0" gravcomp="1">
  <inertial pos="0 -0 0" mass="4.0"
            diaginertia="0.016 0.016 0.008"/>
  <joint name="joint1" class="arm"
         range="-2.967060 2.967060"/>
  <geom class="collision" type="capsule" size="0.08" fromto="0 0 -0.08 0 0 0.08"/><geom class="visual" type="capsule" size="0.08" fromto="0 0 -0.08 0 0 0.08"/>
<body name="link2" pos="0 -0 0" quat="0.7071067812 -0.7071067812 0 0" gravcomp="1">
  <inertial pos="0 -0.21 1.285879139e-17" mass="4.0"
            diaginertia="0.016 0.016 0.008"/>
  <joint name="joint2" class="arm"
         range="-2.094395 2.094395"/>
  <geom class="collision" type="capsule" size="0.08" fromto="0 0 -0.08 0 0 0.08"/><geom class="visual" type="capsule" size="0.08" fromto="0 0 -0.08 0 0 0.08"/><geom class="collision" type="capsule" size="0.072" fromto="0 0 0 0 -0.42 2.571758278e-17"/><geom class="visual" type="capsule" size="0.072" fromto="0 0 0 0 -0.42 2.571758278e-17"/>
<body name="link3" pos="0 -0.42 2.571758278e-17" quat="0.7071067812 0.7071067812 0 0" gravcomp="1">
  <inertial pos="0 0 0" mass="3.0"
            diaginertia="0.012 0.012 0.006"/>
  <joint name="joint3" class="arm"
         range="-2.967060 2.967060"/>
  <geom class="collision" type="capsule" size="0.07" fromto="0 0 -0.07 0 0 0.07"/><geom class="visual" type="capsule" size="0.07" fromto="0 0 -0.07 0 0 0.07"/>
<body name="link4" pos="0 0 0" quat="0.7071067812 0.7071067812 0 0" gravcomp="1">
  <inertial pos="0 0.2 1.224646799e-17" mass="2.7"
            diaginertia="0.0108 0.0108 0.0054"/>
  <joint name="joint4" class="arm"
         range="-2.094395 2.094395"/>
  <geom class="collision" type="capsule" size="0.07" fromto="0 0 -0.07 0 0 0.07"/><geom class="visual" type="capsule" size="0.07" fromto="0 0 -0.07 0 0 0.07"/><geom class="collision" type="capsule" size="0.063" fromto="0 0 0 0 0.4 2.449293598e-17"/><geom class="visual" type="capsule" size="0.063" fromto="0 0 0 0 0.4 2.449293598e-17"/>
<body name="link5" pos="0 0.4 2.449293598e-17" quat="0.7071067812 -0.7071067812 0 0" gravcomp="1">
  <inertial pos="0 -0 0" mass="1.7"
            diaginertia="0.0068 0.0068 0.0034"/>
  <joint name="joint5" class="arm"
         range="-2.967060 2.967060"/>
  <geom class="collision" type="capsule" size="0.06" fromto="0 0 -0.06 0 0 0.06"/><geom class="visual" type="capsule" size="0.06" fromto="0 0 -0.06 0 0 0.06"/>
<body name="link6" pos="0 -0 0" quat="0.7071067812 -0.7071067812 0 0" gravcomp="1">
  <inertial pos="0 0 0" mass="1.8"
            diaginertia="0.0072 0.0072 0.0036"/>
  <joint name="joint6" class="arm"
         range="-2.094395 2.094395"/>
  <geom class="collision" type="capsule" size="0.06" fromto="0 0 -0.06 0 0 0.06"/><geom class="visual" type="capsule" size="0.06" fromto="0 0 -0.06 0 0 0.06"/>
<body name="link7" pos="0 0 0" quat="0.7071067812 0.7071067812 0 0" gravcomp="1">
  <inertial pos="0 0 0.063" mass="0.3"
            diaginertia="0.0012 0.0012 0.0006"/>
  <joint name="joint7" class="arm"
         range="-3.054326 3.054326"/>
  <geom class="collision" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05"/><geom class="visual" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 0.05"/><geom class="collision" type="capsule" size="0.045" fromto="0 0 0 0 0 0.126"/><geom class="visual" type="capsule" size="0.045" fromto="0 0 0 0 0 0.126"/>
<body name="flange" pos="0 0 0.126"><site name="palm" pos="0 0 0.03" size="0.005" group="4"/><geom class="collision" type="cylinder" size="0.04 0.015" pos="0 0 0.015"/><geom class="visual" type="cylinder" size="0.04 0.015" pos="0 0 0.015"/></body></body></body></body></body></body></body></body>
    </body>
  </worldbody>
  <actuator>
    <position name="joint1" joint="joint1" kp="5000" kv="500.0" ctrlrange="-2.967060 2.967060" forcerange="-320 320"/>
    <position name="joint2" joint="joint2" kp="5000" kv="500.0" ctrlrange="-2.094395 2.094395" forcerange="-320 320"/>
    <position name="joint3" joint="joint3" kp="3000" kv="300.0" ctrlrange="-2.967060 2.967060" forcerange="-176 176"/>
    <position name="joint4" joint="joint4" kp="3000" kv="300.0" ctrlrange="-2.094395 2.094395" forcerange="-176 176"/>
    <position name="joint5" joint="joint5" kp="1500" kv="150.0" ctrlrange="-2.967060 2.967060" forcerange="-110 110"/>
    <position name="joint6" joint="joint6" kp="800" kv="80.0" ctrlrange="-2.094395 2.094395" forcerange="-40 40"/>
    <position name="joint7" joint="joint7" kp="800" kv="80.0" ctrlrange="-3.054326 3.054326" forcerange="-40 40"/>
    
  </actuator>
  <keyframe>
    <key name="home" qpos="0 0.5235987756 0 -1.396263402 0 1.221730476 0" ctrl="0 0.5235987756 0 -1.396263402 0 1.221730476 0"/>
  </keyframe>
</mujoco>
