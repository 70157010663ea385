<mujoco model="wheel">
  <!-- One wheel (free body, z = symmetry axis) for viewing or MjSpec attachment. -->
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.05" rgba="0.8 0.8 0.8 1"/>
    <body name="wheel" pos="0 0 0.021" quat="1 0 0 0">
      <freejoint name="wheel_free"/>
      <geom name="wheel_g0" type="box" size="0.0265 0.0187564 0.02" pos="0.0435 0 0" quat="1 0 0 0" rgba="0.15 0.15 0.17 1" density="209.572" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="wheel_g1" type="box" size="0.0265 0.0187564 0.02" pos="0.0376721 0.02175 0" quat="0.965926 0 0 0.258819" rgba="0.15 0.15 0.17 1" density="209.572" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="wheel_g2" type="box" size="0.0265 0.0187564 0.02" pos="0.02175 0.0376721 0" quat="0.866025 0 0 0.5" rgba="0.15 0.15 0.17 1" density="209.572" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="wheel_g3" type="box" size="0.0265 0.0187564 0.02" pos="2.66361e-18 0.0435 0" quat="0.707107 0 0 0.707107" rgba="0.15 0.15 0.17 1" density="209.572" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="wheel_g4" type="box" size="0.0265 0.0187564 0.02" pos="-0.02175 0.0376721 0" quat="0.5 0 0 0.866025" rgba="0.15 0.15 0.17 1" density="209.572" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="wheel_g5" type="box" size="0.0265 0.0187564 0.02" pos="-0.0376721 0.02175 0" quat="0.258819 0 0 0.965926" rgba="0.15 0.15 0.17 1" density="209.572" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="wheel_g6" type="box" size="0.0265 0.0187564 0.02" pos="-0.0435 5.32721e-18 0" quat="6.12323e-17 0 0 1" rgba="0.15 0.15 0.17 1" density="209.572" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="wheel_g7" type="box" size="0.0265 0.0187564 0.02" pos="-0.0376721 -0.02175 0" quat="-0.258819 0 0 0.965926" rgba="0.15 0.15 0.17 1" density="209.572" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="wheel_g8" type="box" size="0.0265 0.0187564 0.02" pos="-0.02175 -0.0376721 0" quat="-0.5 0 0 0.866025" rgba="0.15 0.15 0.17 1" density="209.572" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="wheel_g9" type="box" size="0.0265 0.0187564 0.02" pos="-7.99082e-18 -0.0435 0" quat="-0.707107 0 0 0.707107" rgba="0.15 0.15 0.17 1" density="209.572" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="wheel_g10" type="box" size="0.0265 0.0187564 0.02" pos="0.02175 -0.0376721 0" quat="-0.866025 0 0 0.5" rgba="0.15 0.15 0.17 1" density="209.572" friction="1 0.01 0.001" condim="4" group="1"/>
      <geom name="wheel_g11" type="box" size="0.0265 0.0187564 0.02" pos="0.0376721 -0.02175 0" quat="-0.965926 0 0 0.258819" rgba="0.15 0.15 0.17 1" density="209.572" friction="1 0.01 0.001" condim="4" group="1"/>
      <site name="wheel_centre" size="0.005" group="4"/>
    </body>
  </worldbody>
</mujoco>
