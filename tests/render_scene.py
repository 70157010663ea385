"""A small scene for the rendering tests, until (and besides) the project's ``scene.xml``.

A table, a free box that the tests move, a two-link arm, a mocap sphere, a light, and two
cameras, with an off-screen buffer of 640x480.
"""

SCENE_XML = """
<mujoco model="render-test">
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".85 .85 .85" rgb2=".7 .7 .7"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance=".2"/>
    <texture type="skybox" builtin="gradient" rgb1=".6 .7 .8" rgb2=".2 .25 .3"
             width="256" height="256"/>
  </asset>
  <worldbody>
    <light pos="0 -1 3" dir="0 .3 -1" castshadow="true"/>
    <geom name="floor" type="plane" size="2 2 .1" material="grid"/>
    <geom name="table" type="box" pos="0 .4 .35" size=".5 .3 .02" rgba=".6 .45 .3 1"/>
    <geom name="post" type="cylinder" pos=".3 .5 .45" size=".05 .08" rgba=".2 .6 .2 1"/>
    <body name="box" pos="0 .4 .45">
      <freejoint/>
      <geom type="box" size=".05 .05 .05" rgba=".9 .2 .1 1"/>
    </body>
    <body name="upper" pos="0 -.2 .5">
      <joint name="shoulder" type="hinge" axis="1 0 0" range="-2 2"/>
      <geom type="capsule" fromto="0 0 0 0 .3 0" size=".03" rgba=".3 .3 .8 1"/>
      <body name="fore" pos="0 .3 0">
        <joint name="elbow" type="hinge" axis="1 0 0" range="-2 2"/>
        <geom type="capsule" fromto="0 0 0 0 .25 0" size=".025" rgba=".3 .3 .8 1"/>
        <site name="palm" pos="0 .25 0" size=".01"/>
      </body>
    </body>
    <body name="target" mocap="true" pos="-.3 .3 .5">
      <geom type="sphere" size=".06" rgba="1 .8 0 1" contype="0" conaffinity="0"/>
    </body>
    <camera name="front" pos="1.2 -1.0 1.1" xyaxes=".64 .77 0 -.35 .29 .89"/>
    <camera name="top" pos="0 .2 2.5" xyaxes="1 0 0 0 1 0"/>
  </worldbody>
  <actuator>
    <position name="shoulder" joint="shoulder" kp="20"/>
    <position name="elbow" joint="elbow" kp="20"/>
  </actuator>
</mujoco>
"""
