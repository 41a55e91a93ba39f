<!-- Written by `python -m graspxl_jax.hands --write-files hands` from the mano
     builder (graspxl_jax/hands/mano.py); open: python -m mujoco.viewer --mjcf scene.xml -->
<mujoco model="mano scene">
  <include file="mano.xml"/>
  <visual>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>
  <worldbody>
    <light pos="0.4 0.3 0.8" dir="-0.4 -0.3 -0.8" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="0.5 0.5 0.01" pos="0 0 -0.12" rgba="0.8 0.8 0.8 1"
          contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
