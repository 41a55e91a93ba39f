<!-- Written by `python -m graspxl_jax.hands --write-files hands` from the faive builder (graspxl_jax/hands/faive.py): edit the builder, not this file. -->
<mujoco model="faive">
  <compiler angle="radian" />
  <worldbody>
    <body name="palm">
      <geom name="palm_col" size="0.014 0.0385 0.0425" pos="0.002 -0.012 0.0425" type="box" contype="2" mass="0.137" />
      <body name="thumb_base" pos="0.0163 0.0239 0.0256">
        <joint name="root2thumb_base" range="0 2.27" armature="0.001" damping="0.05" axis="0.648913 -0.297206 -0.700414" limited="true" />
        <geom name="thumb_base_col" size="0.011 0.00751299" pos="0.002 0.00715 -0.00115" quat="0.759298 0.626687 -0.175297 0" type="capsule" contype="2" mass="0.0026" />
        <body name="thumb_pp" pos="0.004 0.0143 -0.0023">
          <joint name="thumb_base2pp" range="-1.66 1.05" armature="0.001" damping="0.05" axis="-0.711762 0.0881952 -0.696862" limited="true" />
          <geom name="thumb_pp_col" size="0.0095 0.0189789" pos="0.0038 0.0176 -0.006" quat="0.811215 0.571577 -0.123409 0" type="capsule" contype="2" mass="0.0084" />
          <body name="thumb_mp_virt" pos="0.0076 0.0352 -0.012">
            <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
            <joint name="thumb_pp2mp_virt" range="0 0.96" armature="0.001" damping="0.05" axis="0.954603 -0.284401 -0.0886002" limited="true" />
            <body name="thumb_mp" pos="0.0032 0.0114 -0.0022">
              <joint name="thumb_pp2mp" range="0 0.96" armature="0.001" damping="0.05" axis="0.954603 -0.284401 -0.0886002" limited="true" />
              <geom name="thumb_mp_col" size="0.009 0.0132186" pos="0.0036 0.0125 -0.00235" quat="0.767391 0.616135 -0.177447 0" type="capsule" contype="2" mass="0.0056" />
              <body name="thumb_dp_virt" pos="0.0072 0.025 -0.0047">
                <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
                <joint name="thumb_mp2dp_virt" range="0 0.68" armature="0.001" damping="0.05" axis="0.954603 -0.284401 -0.0886002" limited="true" />
                <body name="thumb_dp" pos="0.0024 0.0086 -0.0016">
                  <joint name="thumb_mp2dp" range="0 0.68" armature="0.001" damping="0.05" axis="0.954603 -0.284401 -0.0886002" limited="true" />
                  <geom name="thumb_dp_col" size="0.0085 0.00775" pos="0.00209531 0.00733358 -0.00137505" quat="0.767276 0.616642 -0.176183 0" type="capsule" contype="2" mass="0.004" />
                  <site name="thumb_tip" size="0.004" pos="0.00419062 0.0146672 -0.00275009" />
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="index_pp_virt" pos="-0.0079 0.0238 0.0794">
        <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
        <joint name="root2index_pp_virt" range="0 0.83" armature="0.001" damping="0.05" axis="0.0905027 0.99043 -0.104203" limited="true" />
        <body name="index_pp" pos="-0.0022 0.0021 0.0178">
          <joint name="root2index_pp" range="0 0.83" armature="0.001" damping="0.05" axis="0.0905027 0.99043 -0.104203" limited="true" />
          <geom name="index_pp_col" size="0.0105 0.0155105" pos="-0.00185 0.00175 0.0153" quat="0.0823717 0.684865 0.724 0" type="capsule" contype="2" mass="0.0091" />
          <body name="index_mp_virt" pos="-0.0037 0.0035 0.0306">
            <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
            <joint name="index_pp2mp_virt" range="0 0.96" armature="0.001" damping="0.05" axis="0.0905027 0.99043 -0.104203" limited="true" />
            <body name="index_mp" pos="-0.0014 0.0014 0.0118">
              <joint name="index_pp2mp" range="0 0.96" armature="0.001" damping="0.05" axis="0.0905027 0.99043 -0.104203" limited="true" />
              <geom name="index_mp_col" size="0.0095 0.0117619" pos="-0.0014 0.00135 0.0116" quat="0.0829624 0.691743 0.717363 0" type="capsule" contype="2" mass="0.0048" />
              <body name="index_dp_virt" pos="-0.0028 0.0027 0.0232">
                <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
                <joint name="index_mp2dp_virt" range="0 0.68" armature="0.001" damping="0.05" axis="0.0905027 0.99043 -0.104203" limited="true" />
                <body name="index_dp" pos="-0.0011 0.001 0.0088">
                  <joint name="index_mp2dp" range="0 0.68" armature="0.001" damping="0.05" axis="0.0905027 0.99043 -0.104203" limited="true" />
                  <geom name="index_dp_col" size="0.0085 0.00695" pos="-0.000835326 0.000792488 0.00685395" quat="0.0831249 0.685878 0.722953 0" type="capsule" contype="2" mass="0.0039" />
                  <site name="index_tip" size="0.004" pos="-0.00167065 0.00158498 0.0137079" />
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="middle_pp_virt" pos="-0.0097 0 0.0816">
        <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
        <joint name="root2middle_pp_virt" range="0 0.83" armature="0.001" damping="0.05" axis="0 1 0" limited="true" />
        <body name="middle_pp" pos="-0.0022 0 0.0179">
          <joint name="root2middle_pp" range="0 0.83" armature="0.001" damping="0.05" axis="0 1 0" limited="true" />
          <geom name="middle_pp_col" size="0.0105 0.0174766" pos="-0.0021 0 0.01735" quat="0.0601894 0 0.998187 0" type="capsule" contype="2" mass="0.0104" />
          <body name="middle_mp_virt" pos="-0.0042 0 0.0347">
            <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
            <joint name="middle_pp2mp_virt" range="0 0.96" armature="0.001" damping="0.05" axis="0 1 0" limited="true" />
            <body name="middle_mp" pos="-0.0015 0 0.0119">
              <joint name="middle_pp2mp" range="0 0.96" armature="0.001" damping="0.05" axis="0 1 0" limited="true" />
              <geom name="middle_mp_col" size="0.0095 0.0127446" pos="-0.00155 0 0.01265" quat="0.0609232 0 0.998142 0" type="capsule" contype="2" mass="0.0054" />
              <body name="middle_dp_virt" pos="-0.0031 0 0.0253">
                <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
                <joint name="middle_mp2dp_virt" range="0 0.68" armature="0.001" damping="0.05" axis="0 1 0" limited="true" />
                <site name="middle_j3" size="0.004" pos="-0.00055 0 0.0045" />
                <body name="middle_dp" pos="-0.0011 0 0.009">
                  <joint name="middle_mp2dp" range="0 0.68" armature="0.001" damping="0.05" axis="0 1 0" limited="true" />
                  <geom name="middle_dp_col" size="0.0085 0.00695" pos="-0.000844711 0 0.00689848" quat="0.0608835 0 0.998145 0" type="capsule" contype="2" mass="0.0039" />
                  <site name="middle_tip" size="0.004" pos="-0.00168942 0 0.013797" />
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="ring_pp_virt" pos="-0.0082 -0.0236 0.0765">
        <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
        <joint name="root2ring_pp_virt" range="0 0.83" armature="0.001" damping="0.05" axis="-0.0905027 0.99043 0.104203" limited="true" />
        <body name="ring_pp" pos="-0.0022 -0.0021 0.0177">
          <joint name="root2ring_pp" range="0 0.83" armature="0.001" damping="0.05" axis="-0.0905027 0.99043 0.104203" limited="true" />
          <geom name="ring_pp_col" size="0.0105 0.0155105" pos="-0.00185 -0.00175 0.0153" quat="0.0823717 -0.684865 0.724 0" type="capsule" contype="2" mass="0.0091" />
          <body name="ring_mp_virt" pos="-0.0037 -0.0035 0.0306">
            <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
            <joint name="ring_pp2mp_virt" range="0 0.96" armature="0.001" damping="0.05" axis="-0.0905027 0.99043 0.104203" limited="true" />
            <body name="ring_mp" pos="-0.0014 -0.0014 0.0118">
              <joint name="ring_pp2mp" range="0 0.96" armature="0.001" damping="0.05" axis="-0.0905027 0.99043 0.104203" limited="true" />
              <geom name="ring_mp_col" size="0.0095 0.0117619" pos="-0.0014 -0.00135 0.0116" quat="0.0829624 -0.691743 0.717363 0" type="capsule" contype="2" mass="0.0048" />
              <body name="ring_dp_virt" pos="-0.0028 -0.0027 0.0232">
                <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
                <joint name="ring_mp2dp_virt" range="0 0.68" armature="0.001" damping="0.05" axis="-0.0905027 0.99043 0.104203" limited="true" />
                <body name="ring_dp" pos="-0.0011 -0.001 0.0089">
                  <joint name="ring_mp2dp" range="0 0.68" armature="0.001" damping="0.05" axis="-0.0905027 0.99043 0.104203" limited="true" />
                  <geom name="ring_dp_col" size="0.0085 0.00695" pos="-0.000832795 -0.000790087 0.00685454" quat="0.0828712 -0.685893 0.722968 0" type="capsule" contype="2" mass="0.0039" />
                  <site name="ring_tip" size="0.004" pos="-0.00166559 -0.00158017 0.0137091" />
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="pinky_pp_virt" pos="-0.0032 -0.0467 0.0659">
        <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
        <joint name="root2pinky_pp_virt" range="0 0.83" armature="0.001" damping="0.05" axis="-0.214194 0.950973 0.223094" limited="true" />
        <body name="pinky_pp" pos="-0.0018 -0.0045 0.0173">
          <joint name="root2pinky_pp" range="0 0.83" armature="0.001" damping="0.05" axis="-0.214194 0.950973 0.223094" limited="true" />
          <geom name="pinky_pp_col" size="0.0105 0.0134975" pos="-0.0014 -0.00335 0.013" quat="0.135755 -0.914127 0.382023 0" type="capsule" contype="2" mass="0.0084" />
          <body name="pinky_mp_virt" pos="-0.0028 -0.0067 0.026">
            <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
            <joint name="pinky_pp2mp_virt" range="0 0.96" armature="0.001" damping="0.05" axis="-0.214194 0.950973 0.223094" limited="true" />
            <body name="pinky_mp" pos="-0.0012 -0.003 0.0116">
              <joint name="pinky_pp2mp" range="0 0.96" armature="0.001" damping="0.05" axis="-0.214194 0.950973 0.223094" limited="true" />
              <geom name="pinky_mp_col" size="0.0095 0.00970477" pos="-0.001 -0.0024 0.00935" quat="0.135196 -0.914602 0.381084 0" type="capsule" contype="2" mass="0.0045" />
              <body name="pinky_dp_virt" pos="-0.002 -0.0048 0.0187">
                <inertial pos="0 0 0" mass="0.001" diaginertia="4e-10 4e-10 3e-10" />
                <joint name="pinky_mp2dp_virt" range="0 0.68" armature="0.001" damping="0.05" axis="-0.214194 0.950973 0.223094" limited="true" />
                <body name="pinky_dp" pos="-0.001 -0.0023 0.0087">
                  <joint name="pinky_mp2dp" range="0 0.68" armature="0.001" damping="0.05" axis="-0.214194 0.950973 0.223094" limited="true" />
                  <geom name="pinky_dp_col" size="0.0085 0.00695" pos="-0.000732517 -0.00173362 0.00669033" quat="0.136681 -0.912501 0.385564 0" type="capsule" contype="2" mass="0.0039" />
                  <site name="pinky_tip" size="0.004" pos="-0.00146503 -0.00346725 0.0133807" />
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="thumb_pp" body2="thumb_mp" />
    <exclude body1="thumb_mp" body2="thumb_dp" />
    <exclude body1="palm" body2="index_pp" />
    <exclude body1="index_pp" body2="index_mp" />
    <exclude body1="index_mp" body2="index_dp" />
    <exclude body1="palm" body2="middle_pp" />
    <exclude body1="middle_pp" body2="middle_mp" />
    <exclude body1="middle_mp" body2="middle_dp" />
    <exclude body1="palm" body2="ring_pp" />
    <exclude body1="ring_pp" body2="ring_mp" />
    <exclude body1="ring_mp" body2="ring_dp" />
    <exclude body1="palm" body2="pinky_pp" />
    <exclude body1="pinky_pp" body2="pinky_mp" />
    <exclude body1="pinky_mp" body2="pinky_dp" />
  </contact>
  <equality>
    <joint name="couple_thumb_pp2mp_virt" joint1="thumb_pp2mp_virt" joint2="thumb_pp2mp" />
    <joint name="couple_thumb_mp2dp_virt" joint1="thumb_mp2dp_virt" joint2="thumb_pp2mp" polycoef="0 0.71 0 0 0" />
    <joint name="couple_thumb_mp2dp" joint1="thumb_mp2dp" joint2="thumb_mp2dp_virt" />
    <joint name="couple_root2index_pp_virt" joint1="root2index_pp_virt" joint2="root2index_pp" />
    <joint name="couple_index_pp2mp_virt" joint1="index_pp2mp_virt" joint2="index_pp2mp" />
    <joint name="couple_index_mp2dp_virt" joint1="index_mp2dp_virt" joint2="index_pp2mp" polycoef="0 0.71 0 0 0" />
    <joint name="couple_index_mp2dp" joint1="index_mp2dp" joint2="index_mp2dp_virt" />
    <joint name="couple_root2middle_pp_virt" joint1="root2middle_pp_virt" joint2="root2middle_pp" />
    <joint name="couple_middle_pp2mp_virt" joint1="middle_pp2mp_virt" joint2="middle_pp2mp" />
    <joint name="couple_middle_mp2dp_virt" joint1="middle_mp2dp_virt" joint2="middle_pp2mp" polycoef="0 0.71 0 0 0" />
    <joint name="couple_middle_mp2dp" joint1="middle_mp2dp" joint2="middle_mp2dp_virt" />
    <joint name="couple_root2ring_pp_virt" joint1="root2ring_pp_virt" joint2="root2ring_pp" />
    <joint name="couple_ring_pp2mp_virt" joint1="ring_pp2mp_virt" joint2="ring_pp2mp" />
    <joint name="couple_ring_mp2dp_virt" joint1="ring_mp2dp_virt" joint2="ring_pp2mp" polycoef="0 0.71 0 0 0" />
    <joint name="couple_ring_mp2dp" joint1="ring_mp2dp" joint2="ring_mp2dp_virt" />
    <joint name="couple_root2pinky_pp_virt" joint1="root2pinky_pp_virt" joint2="root2pinky_pp" />
    <joint name="couple_pinky_pp2mp_virt" joint1="pinky_pp2mp_virt" joint2="pinky_pp2mp" />
    <joint name="couple_pinky_mp2dp_virt" joint1="pinky_mp2dp_virt" joint2="pinky_pp2mp" polycoef="0 0.71 0 0 0" />
    <joint name="couple_pinky_mp2dp" joint1="pinky_mp2dp" joint2="pinky_mp2dp_virt" />
  </equality>
  <actuator>
    <general name="act_root2thumb_base" joint="root2thumb_base" ctrlrange="0 2.27" ctrllimited="true" forcelimited="true" forcerange="-1 1" input="pos" biastype="affine" biasprm="0 -1" />
    <general name="act_thumb_base2pp" joint="thumb_base2pp" ctrlrange="-1.66 1.05" ctrllimited="true" forcelimited="true" forcerange="-1 1" input="pos" biastype="affine" biasprm="0 -1" />
    <general name="act_thumb_pp2mp" joint="thumb_pp2mp" ctrlrange="0 0.96" ctrllimited="true" forcelimited="true" forcerange="-1 1" input="pos" biastype="affine" gainprm="4" biasprm="0 -4" />
    <general name="act_root2index_pp" joint="root2index_pp" ctrlrange="0 0.83" ctrllimited="true" forcelimited="true" forcerange="-1 1" input="pos" biastype="affine" gainprm="2" biasprm="0 -2" />
    <general name="act_index_pp2mp" joint="index_pp2mp" ctrlrange="0 0.96" ctrllimited="true" forcelimited="true" forcerange="-1 1" input="pos" biastype="affine" gainprm="4" biasprm="0 -4" />
    <general name="act_root2middle_pp" joint="root2middle_pp" ctrlrange="0 0.83" ctrllimited="true" forcelimited="true" forcerange="-1 1" input="pos" biastype="affine" gainprm="2" biasprm="0 -2" />
    <general name="act_middle_pp2mp" joint="middle_pp2mp" ctrlrange="0 0.96" ctrllimited="true" forcelimited="true" forcerange="-1 1" input="pos" biastype="affine" gainprm="4" biasprm="0 -4" />
    <general name="act_root2ring_pp" joint="root2ring_pp" ctrlrange="0 0.83" ctrllimited="true" forcelimited="true" forcerange="-1 1" input="pos" biastype="affine" gainprm="2" biasprm="0 -2" />
    <general name="act_ring_pp2mp" joint="ring_pp2mp" ctrlrange="0 0.96" ctrllimited="true" forcelimited="true" forcerange="-1 1" input="pos" biastype="affine" gainprm="4" biasprm="0 -4" />
    <general name="act_root2pinky_pp" joint="root2pinky_pp" ctrlrange="0 0.83" ctrllimited="true" forcelimited="true" forcerange="-1 1" input="pos" biastype="affine" gainprm="2" biasprm="0 -2" />
    <general name="act_pinky_pp2mp" joint="pinky_pp2mp" ctrlrange="0 0.96" ctrllimited="true" forcelimited="true" forcerange="-1 1" input="pos" biastype="affine" gainprm="4" biasprm="0 -4" />
  </actuator>
</mujoco>
