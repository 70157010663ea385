<mujoco model="nut">
  <!-- One nut (free body, z = symmetry axis) for viewing or MjSpec attachment. -->
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.05" rgba="0.8 0.8 0.8 1"/>
    <body name="nut" pos="0 0 0.021" quat="1 0 0 0">
      <freejoint name="nut_free"/>
      <geom name="nut_g0" type="box" size="0.0141506 0.025 0.02" pos="0.0291506 0 0" quat="1 0 0 0" rgba="0.85 0.65 0.13 1" density="294.451" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="nut_g1" type="box" size="0.0141506 0.025 0.02" pos="0.0145753 0.0252452 0" quat="0.866025 0 0 0.5" rgba="0.85 0.65 0.13 1" density="294.451" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="nut_g2" type="box" size="0.0141506 0.025 0.02" pos="-0.0145753 0.0252452 0" quat="0.5 0 0 0.866025" rgba="0.85 0.65 0.13 1" density="294.451" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="nut_g3" type="box" size="0.0141506 0.025 0.02" pos="-0.0291506 3.56992e-18 0" quat="6.12323e-17 0 0 1" rgba="0.85 0.65 0.13 1" density="294.451" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="nut_g4" type="box" size="0.0141506 0.025 0.02" pos="-0.0145753 -0.0252452 0" quat="-0.5 0 0 0.866025" rgba="0.85 0.65 0.13 1" density="294.451" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="nut_g5" type="box" size="0.0141506 0.025 0.02" pos="0.0145753 -0.0252452 0" quat="-0.866025 0 0 0.5" rgba="0.85 0.65 0.13 1" density="294.451" friction="1 0.01 0.001" condim="4" group="1"/>
      <site name="nut_centre" size="0.005" group="4"/>
    </body>
  </worldbody>
</mujoco>
