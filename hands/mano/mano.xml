<!-- Written by `python -m graspxl_jax.hands --write-files hands` from the mano builder (graspxl_jax/hands/mano.py): edit the builder, not this file. -->
<mujoco model="mano">
  <compiler angle="radian"/>

  <worldbody>
    <body name="palm">
      <geom name="palm_col" size="0.014 0.037 0.031" pos="0 -0.007 0.031" type="box" contype="2" mass="0.25"/>
      <body name="index1" pos="0 0.021 0.07106">
        <joint name="index1_flex" range="-0.785398 1.74533" armature="0.0025" axis="0 1 0" limited="true"/>
        <joint name="index1_abd" range="-0.349066 0.349066" armature="0.0025" axis="-1 0 0" limited="true"/>
        <joint name="index1_twist" range="-0.174533 0.174533" armature="0.0025" limited="true"/>
        <geom name="index1_col" size="0.0095 0.025175" pos="0 0 0.025175" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
        <body name="index2" pos="0 0 0.05035">
          <joint name="index2_flex" range="0 1.8326" armature="0.0015625" axis="0 1 0" limited="true"/>
          <joint name="index2_abd" range="-0.0872665 0.0872665" armature="0.0015625" axis="-1 0 0" limited="true"/>
          <joint name="index2_twist" range="-0.0872665 0.0872665" armature="0.0015625" limited="true"/>
          <geom name="index2_col" size="0.0085 0.013585" pos="0 0 0.013585" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
          <body name="index3" pos="0 0 0.02717">
            <joint name="index3_flex" range="-0.174533 1.48353" armature="0.0009375" axis="0 1 0" limited="true"/>
            <joint name="index3_abd" range="-0.0872665 0.0872665" armature="0.0009375" axis="-1 0 0" limited="true"/>
            <joint name="index3_twist" range="-0.0872665 0.0872665" armature="0.0009375" limited="true"/>
            <geom name="index3_col" size="0.0075 0.005465" pos="0 0 0.005465" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
            <site name="index_tip" size="0.004" pos="0 0 0.01093"/>
          </body>
        </body>
      </body>
      <body name="middle1" pos="0 0 0.07087">
        <joint name="middle1_flex" range="-0.785398 1.74533" armature="0.0025" axis="0 1 0" limited="true"/>
        <joint name="middle1_abd" range="-0.349066 0.349066" armature="0.0025" axis="-1 0 0" limited="true"/>
        <joint name="middle1_twist" range="-0.174533 0.174533" armature="0.0025" limited="true"/>
        <geom name="middle1_col" size="0.0095 0.026315" pos="0 0 0.026315" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
        <body name="middle2" pos="0 0 0.05263">
          <joint name="middle2_flex" range="0 1.8326" armature="0.0015625" axis="0 1 0" limited="true"/>
          <joint name="middle2_abd" range="-0.0872665 0.0872665" armature="0.0015625" axis="-1 0 0" limited="true"/>
          <joint name="middle2_twist" range="-0.0872665 0.0872665" armature="0.0015625" limited="true"/>
          <geom name="middle2_col" size="0.0085 0.01615" pos="0 0 0.01615" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
          <body name="middle3" pos="0 0 0.0323">
            <joint name="middle3_flex" range="-0.174533 1.48353" armature="0.0009375" axis="0 1 0" limited="true"/>
            <joint name="middle3_abd" range="-0.0872665 0.0872665" armature="0.0009375" axis="-1 0 0" limited="true"/>
            <joint name="middle3_twist" range="-0.0872665 0.0872665" armature="0.0009375" limited="true"/>
            <geom name="middle3_col" size="0.0075 0.00651" pos="0 0 0.00651" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
            <site name="middle_tip" size="0.004" pos="0 0 0.01302"/>
            <site name="middle_j3" size="0.004"/>
          </body>
        </body>
      </body>
      <body name="little1" pos="0 -0.038 0.05605">
        <joint name="little1_flex" range="-0.785398 1.74533" armature="0.0025" axis="0 1 0" limited="true"/>
        <joint name="little1_abd" range="-0.349066 0.349066" armature="0.0025" axis="-1 0 0" limited="true"/>
        <joint name="little1_twist" range="-0.174533 0.174533" armature="0.0025" limited="true"/>
        <geom name="little1_col" size="0.008 0.01957" pos="0 0 0.01957" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
        <body name="little2" pos="0 0 0.03914">
          <joint name="little2_flex" range="0 1.8326" armature="0.0015625" axis="0 1 0" limited="true"/>
          <joint name="little2_abd" range="-0.0872665 0.0872665" armature="0.0015625" axis="-1 0 0" limited="true"/>
          <joint name="little2_twist" range="-0.0872665 0.0872665" armature="0.0015625" limited="true"/>
          <geom name="little2_col" size="0.0072 0.011115" pos="0 0 0.011115" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
          <body name="little3" pos="0 0 0.02223">
            <joint name="little3_flex" range="-0.174533 1.48353" armature="0.0009375" axis="0 1 0" limited="true"/>
            <joint name="little3_abd" range="-0.0872665 0.0872665" armature="0.0009375" axis="-1 0 0" limited="true"/>
            <joint name="little3_twist" range="-0.0872665 0.0872665" armature="0.0009375" limited="true"/>
            <geom name="little3_col" size="0.0065 0.005585" pos="0 0 0.005585" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
            <site name="little_tip" size="0.004" pos="0 0 0.01117"/>
          </body>
        </body>
      </body>
      <body name="ring1" pos="0 -0.019 0.06384">
        <joint name="ring1_flex" range="-0.785398 1.74533" armature="0.0025" axis="0 1 0" limited="true"/>
        <joint name="ring1_abd" range="-0.349066 0.349066" armature="0.0025" axis="-1 0 0" limited="true"/>
        <joint name="ring1_twist" range="-0.174533 0.174533" armature="0.0025" limited="true"/>
        <geom name="ring1_col" size="0.009 0.024605" pos="0 0 0.024605" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
        <body name="ring2" pos="0 0 0.04921">
          <joint name="ring2_flex" range="0 1.8326" armature="0.0015625" axis="0 1 0" limited="true"/>
          <joint name="ring2_abd" range="-0.0872665 0.0872665" armature="0.0015625" axis="-1 0 0" limited="true"/>
          <joint name="ring2_twist" range="-0.0872665 0.0872665" armature="0.0015625" limited="true"/>
          <geom name="ring2_col" size="0.008 0.015675" pos="0 0 0.015675" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
          <body name="ring3" pos="0 0 0.03135">
            <joint name="ring3_flex" range="-0.174533 1.48353" armature="0.0009375" axis="0 1 0" limited="true"/>
            <joint name="ring3_abd" range="-0.0872665 0.0872665" armature="0.0009375" axis="-1 0 0" limited="true"/>
            <joint name="ring3_twist" range="-0.0872665 0.0872665" armature="0.0009375" limited="true"/>
            <geom name="ring3_col" size="0.007 0.006665" pos="0 0 0.006665" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
            <site name="ring_tip" size="0.004" pos="0 0 0.01333"/>
          </body>
        </body>
      </body>
      <body name="thumb1" pos="0.01 0.019 0.02" quat="0.865141 -0.30506 0.0338609 -0.39664">
        <joint name="thumb1_flex" range="-0.349066 0.785398" armature="0.003125" axis="0 1 0" limited="true"/>
        <joint name="thumb1_abd" range="-0.174533 1.22173" armature="0.003125" axis="-1 0 0" limited="true"/>
        <joint name="thumb1_twist" range="-0.349066 0.349066" armature="0.003125" limited="true"/>
        <geom name="thumb1_col" size="0.011 0.023845" pos="0 0 0.023845" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
        <body name="thumb2" pos="0 0 0.04769">
          <joint name="thumb2_flex" range="0 0.977384" armature="0.0015625" axis="0 1 0" limited="true"/>
          <joint name="thumb2_abd" range="-0.174533 0.174533" armature="0.0015625" axis="-1 0 0" limited="true"/>
          <joint name="thumb2_twist" range="-0.174533 0.174533" armature="0.0015625" limited="true"/>
          <geom name="thumb2_col" size="0.0095 0.01862" pos="0 0 0.01862" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
          <body name="thumb3" pos="0 0 0.03724">
            <joint name="thumb3_flex" range="-0.349066 1.27409" armature="0.0009375" axis="0 1 0" limited="true"/>
            <joint name="thumb3_abd" range="-0.0872665 0.0872665" armature="0.0009375" axis="-1 0 0" limited="true"/>
            <joint name="thumb3_twist" range="-0.0872665 0.0872665" armature="0.0009375" limited="true"/>
            <geom name="thumb3_col" size="0.0085 0.01076" pos="0 0 0.01076" quat="0 1 0 0" type="capsule" contype="2" density="1100"/>
            <site name="thumb_tip" size="0.004" pos="0 0 0.02152"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="act_index1_flex" joint="index1_flex" ctrlrange="-0.785398 1.74533" ctrllimited="true" input="pos" biastype="affine" gainprm="4" biasprm="0 -4 -0.2"/>
    <general name="act_index1_abd" joint="index1_abd" ctrlrange="-0.349066 0.349066" ctrllimited="true" input="pos" biastype="affine" gainprm="4" biasprm="0 -4 -0.2"/>
    <general name="act_index1_twist" joint="index1_twist" ctrlrange="-0.174533 0.174533" ctrllimited="true" input="pos" biastype="affine" gainprm="4" biasprm="0 -4 -0.2"/>
    <general name="act_index2_flex" joint="index2_flex" ctrlrange="0 1.8326" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_index2_abd" joint="index2_abd" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_index2_twist" joint="index2_twist" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_index3_flex" joint="index3_flex" ctrlrange="-0.174533 1.48353" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_index3_abd" joint="index3_abd" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_index3_twist" joint="index3_twist" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_middle1_flex" joint="middle1_flex" ctrlrange="-0.785398 1.74533" ctrllimited="true" input="pos" biastype="affine" gainprm="4" biasprm="0 -4 -0.2"/>
    <general name="act_middle1_abd" joint="middle1_abd" ctrlrange="-0.349066 0.349066" ctrllimited="true" input="pos" biastype="affine" gainprm="4" biasprm="0 -4 -0.2"/>
    <general name="act_middle1_twist" joint="middle1_twist" ctrlrange="-0.174533 0.174533" ctrllimited="true" input="pos" biastype="affine" gainprm="4" biasprm="0 -4 -0.2"/>
    <general name="act_middle2_flex" joint="middle2_flex" ctrlrange="0 1.8326" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_middle2_abd" joint="middle2_abd" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_middle2_twist" joint="middle2_twist" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_middle3_flex" joint="middle3_flex" ctrlrange="-0.174533 1.48353" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_middle3_abd" joint="middle3_abd" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_middle3_twist" joint="middle3_twist" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_little1_flex" joint="little1_flex" ctrlrange="-0.785398 1.74533" ctrllimited="true" input="pos" biastype="affine" gainprm="4" biasprm="0 -4 -0.2"/>
    <general name="act_little1_abd" joint="little1_abd" ctrlrange="-0.349066 0.349066" ctrllimited="true" input="pos" biastype="affine" gainprm="4" biasprm="0 -4 -0.2"/>
    <general name="act_little1_twist" joint="little1_twist" ctrlrange="-0.174533 0.174533" ctrllimited="true" input="pos" biastype="affine" gainprm="4" biasprm="0 -4 -0.2"/>
    <general name="act_little2_flex" joint="little2_flex" ctrlrange="0 1.8326" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_little2_abd" joint="little2_abd" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_little2_twist" joint="little2_twist" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_little3_flex" joint="little3_flex" ctrlrange="-0.174533 1.48353" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_little3_abd" joint="little3_abd" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_little3_twist" joint="little3_twist" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_ring1_flex" joint="ring1_flex" ctrlrange="-0.785398 1.74533" ctrllimited="true" input="pos" biastype="affine" gainprm="4" biasprm="0 -4 -0.2"/>
    <general name="act_ring1_abd" joint="ring1_abd" ctrlrange="-0.349066 0.349066" ctrllimited="true" input="pos" biastype="affine" gainprm="4" biasprm="0 -4 -0.2"/>
    <general name="act_ring1_twist" joint="ring1_twist" ctrlrange="-0.174533 0.174533" ctrllimited="true" input="pos" biastype="affine" gainprm="4" biasprm="0 -4 -0.2"/>
    <general name="act_ring2_flex" joint="ring2_flex" ctrlrange="0 1.8326" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_ring2_abd" joint="ring2_abd" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_ring2_twist" joint="ring2_twist" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_ring3_flex" joint="ring3_flex" ctrlrange="-0.174533 1.48353" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_ring3_abd" joint="ring3_abd" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_ring3_twist" joint="ring3_twist" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_thumb1_flex" joint="thumb1_flex" ctrlrange="-0.349066 0.785398" ctrllimited="true" input="pos" biastype="affine" gainprm="5" biasprm="0 -5 -0.25"/>
    <general name="act_thumb1_abd" joint="thumb1_abd" ctrlrange="-0.174533 1.22173" ctrllimited="true" input="pos" biastype="affine" gainprm="5" biasprm="0 -5 -0.25"/>
    <general name="act_thumb1_twist" joint="thumb1_twist" ctrlrange="-0.349066 0.349066" ctrllimited="true" input="pos" biastype="affine" gainprm="5" biasprm="0 -5 -0.25"/>
    <general name="act_thumb2_flex" joint="thumb2_flex" ctrlrange="0 0.977384" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_thumb2_abd" joint="thumb2_abd" ctrlrange="-0.174533 0.174533" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_thumb2_twist" joint="thumb2_twist" ctrlrange="-0.174533 0.174533" ctrllimited="true" input="pos" biastype="affine" gainprm="2.5" biasprm="0 -2.5 -0.125"/>
    <general name="act_thumb3_flex" joint="thumb3_flex" ctrlrange="-0.349066 1.27409" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_thumb3_abd" joint="thumb3_abd" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
    <general name="act_thumb3_twist" joint="thumb3_twist" ctrlrange="-0.0872665 0.0872665" ctrllimited="true" input="pos" biastype="affine" gainprm="1.5" biasprm="0 -1.5 -0.075"/>
  </actuator>
</mujoco>
