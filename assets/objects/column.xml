<mujoco model="column">
  <!-- One column (free body, z = symmetry axis) for viewing or MjSpec attachment. -->
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.05" rgba="0.8 0.8 0.8 1"/>
    <body name="column" pos="0 0 0.171" quat="1 0 0 0">
      <freejoint name="column_free"/>
      <geom name="column_g0" type="cylinder" size="0.045 0.17" pos="0 0 0" quat="1 0 0 0" rgba="0.2 0.35 0.85 1" density="138.697" friction="1 0.01 0.001" condim="4" group="1"/>
      <site name="column_centre" size="0.005" group="4"/>
    </body>
  </worldbody>
</mujoco>
