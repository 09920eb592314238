<mujoco model="zophobas_morio_scene">
  <compiler angle="radian"/>

  <option gravity="0 0 -9810" o_solref="0.004" o_solimp="0.9 0.95 0.05" integrator="implicitfast" iterations="20" ls_iterations="10">
    <flag override="enable"/>
  </option>

  <size nkey="1"/>

  <statistic meansize="5" extent="30"/>

  <visual>
    <quality offsamples="0" numslices="8" numstacks="4"/>
  </visual>

  <worldbody>
    <geom name="floor" size="600 300 10" type="plane" conaffinity="2" rgba="0.93 0.93 0.9 1"/>
    <geom name="sheet" size="600 300 10" pos="0 0 -10.01" type="box" contype="0" conaffinity="0" rgba="0.97 0.97 0.95 1"/>
    <camera name="top_down" pos="0 0 1400" fovy="38"/>
    <light name="top" pos="0 0 1500" type="directional"/>
    <body name="thorax" pos="0 0 4">
      <joint name="root" type="free"/>
      <geom name="thorax" size="2.5 3.4 2.2" type="ellipsoid" contype="0" conaffinity="0" rgba="0.08 0.06 0.05 1" mass="0.1"/>
      <site name="thorax" size="0.3"/>
      <body name="abdomen" pos="-6 0 0">
        <geom name="abdomen" size="6 3.6 2.2" type="ellipsoid" contype="2" conaffinity="0" rgba="0.08 0.06 0.05 1" mass="0.14"/>
      </body>
      <body name="elytra" pos="-4 0 0.8">
        <geom name="elytra" size="8.2 4 2.8" type="ellipsoid" contype="2" conaffinity="0" rgba="0.08 0.06 0.05 1" mass="0.05"/>
        <site name="electrode_elytron_left" size="0.2" pos="4.92 2.2 1.96" rgba="0.9 0.6 0.1 1"/>
        <site name="electrode_elytron_right" size="0.2" pos="4.92 -2.2 1.96" rgba="0.9 0.6 0.1 1"/>
        <body name="marker_frame" pos="0 0 3.3">
          <geom name="marker_frame" size="6 5 0.2" type="box" contype="0" conaffinity="0" rgba="0.1 0.1 0.1 0.6" mass="0.005"/>
          <geom name="marker_0" size="3" pos="6 0 1" contype="0" conaffinity="0" rgba="0.85 0.85 0.9 1" mass="0.005"/>
          <geom name="marker_1" size="3" pos="-5 5 1" contype="0" conaffinity="0" rgba="0.85 0.85 0.9 1" mass="0.005"/>
          <geom name="marker_2" size="3" pos="-5 -5 1" contype="0" conaffinity="0" rgba="0.85 0.85 0.9 1" mass="0.005"/>
          <site name="marker_0" size="0.5" pos="6 0 1"/>
          <site name="marker_1" size="0.5" pos="-5 5 1"/>
          <site name="marker_2" size="0.5" pos="-5 -5 1"/>
        </body>
      </body>
      <body name="pronotum" pos="5.5 0 0.2">
        <geom name="pronotum" size="2.6 3.4 2" type="ellipsoid" contype="2" conaffinity="0" rgba="0.08 0.06 0.05 1" mass="0.07"/>
        <site name="electrode_pronotum" size="0.2" pos="0 0 2" rgba="0.9 0.6 0.1 1"/>
        <body name="head" pos="5 0 -0.3">
          <geom name="head" size="2 2.2 1.6" type="ellipsoid" contype="2" conaffinity="0" rgba="0.08 0.06 0.05 1" mass="0.05"/>
          <body name="antenna_left" pos="1.2 1.32 0.48" quat="0.968912 0 0 0.247404">
            <geom name="antenna_left" size="0.15 2.02237" pos="2 0 0.3" quat="0.652556 0 -0.75774 0" type="capsule" contype="0" conaffinity="0" rgba="0.1 0.07 0.05 1" mass="0.0025"/>
            <site name="electrode_antenna_left" size="0.2" rgba="0.9 0.6 0.1 1"/>
          </body>
          <body name="antenna_right" pos="1.2 -1.32 0.48" quat="0.968912 0 0 -0.247404">
            <geom name="antenna_right" size="0.15 2.02237" pos="2 0 0.3" quat="0.652556 0 -0.75774 0" type="capsule" contype="0" conaffinity="0" rgba="0.1 0.07 0.05 1" mass="0.0025"/>
            <site name="electrode_antenna_right" size="0.2" rgba="0.9 0.6 0.1 1"/>
          </body>
        </body>
        <body name="coxa_L1" pos="-0.5 1.8 -1.7" quat="0.866025 0 0 0.5">
          <joint name="coxa_L1" range="-1.0472 1.0472" armature="0.5" damping="945.241" axis="0 0 -1" limited="true"/>
          <geom name="coxa_L1" size="0.45 0.6" pos="0.6 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00145299"/>
          <body name="femur_L1" pos="1.2 0 0">
            <joint name="femur_L1" range="-0.698132 1.5708" armature="0.5" damping="866.177" axis="0 -1 0" limited="true"/>
            <geom name="femur_L1" size="0.35 2.5" pos="2.5 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00605413"/>
            <body name="tibia_L1" pos="5 0 0">
              <joint name="tibia_L1" range="0 2.79253" armature="0.5" damping="663.544" axis="0 1 0" limited="true"/>
              <geom name="tibia_L1" size="0.25 2.75" pos="2.75 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00665954"/>
              <geom name="foot_L1" size="0.35" pos="5.5 0 0" contype="2" conaffinity="0" rgba="0.3 0.2 0.15 1" mass="0.0001"/>
              <site name="foot_L1" size="0.1" pos="5.5 0 0"/>
            </body>
          </body>
        </body>
        <body name="coxa_R1" pos="-0.5 -1.8 -1.7" quat="0.866025 0 0 -0.5">
          <joint name="coxa_R1" range="-1.0472 1.0472" armature="0.5" damping="945.241" limited="true"/>
          <geom name="coxa_R1" size="0.45 0.6" pos="0.6 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00145299"/>
          <body name="femur_R1" pos="1.2 0 0">
            <joint name="femur_R1" range="-0.698132 1.5708" armature="0.5" damping="866.177" axis="0 -1 0" limited="true"/>
            <geom name="femur_R1" size="0.35 2.5" pos="2.5 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00605413"/>
            <body name="tibia_R1" pos="5 0 0">
              <joint name="tibia_R1" range="0 2.79253" armature="0.5" damping="663.544" axis="0 1 0" limited="true"/>
              <geom name="tibia_R1" size="0.25 2.75" pos="2.75 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00665954"/>
              <geom name="foot_R1" size="0.35" pos="5.5 0 0" contype="2" conaffinity="0" rgba="0.3 0.2 0.15 1" mass="0.0001"/>
              <site name="foot_R1" size="0.1" pos="5.5 0 0"/>
            </body>
          </body>
        </body>
      </body>
      <body name="coxa_L2" pos="1.5 2.2 -1.8" quat="0.688355 0 0 0.725374">
        <joint name="coxa_L2" range="-1.0472 1.0472" armature="0.5" damping="954.792" axis="0 0 -1" limited="true"/>
        <geom name="coxa_L2" size="0.45 0.7" pos="0.7 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00166667"/>
        <body name="femur_L2" pos="1.4 0 0">
          <joint name="femur_L2" range="-0.698132 1.5708" armature="0.5" damping="862.772" axis="0 -1 0" limited="true"/>
          <geom name="femur_L2" size="0.35 2.5" pos="2.5 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00595238"/>
          <body name="tibia_L2" pos="5 0 0">
            <joint name="tibia_L2" range="0 2.79253" armature="0.5" damping="663.033" axis="0 1 0" limited="true"/>
            <geom name="tibia_L2" size="0.25 2.75" pos="2.75 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00654762"/>
            <geom name="foot_L2" size="0.35" pos="5.5 0 0" contype="2" conaffinity="0" rgba="0.3 0.2 0.15 1" mass="0.0001"/>
            <site name="foot_L2" size="0.1" pos="5.5 0 0"/>
          </body>
        </body>
      </body>
      <body name="coxa_L3" pos="-1.2 2.6 -1.8" quat="0.446198 0 0 0.894934">
        <joint name="coxa_L3" range="-1.0472 1.0472" armature="0.5" damping="1081.13" axis="0 0 -1" limited="true"/>
        <geom name="coxa_L3" size="0.45 0.8" pos="0.8 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00155251"/>
        <body name="femur_L3" pos="1.6 0 0">
          <joint name="femur_L3" range="-0.698132 1.5708" armature="0.5" damping="965.566" axis="0 -1 0" limited="true"/>
          <geom name="femur_L3" size="0.35 3" pos="3 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00582192"/>
          <body name="tibia_L3" pos="6 0 0">
            <joint name="tibia_L3" range="0 2.79253" armature="0.5" damping="683.055" axis="0 1 0" limited="true"/>
            <geom name="tibia_L3" size="0.25 3.5" pos="3.5 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00679224"/>
            <geom name="foot_L3" size="0.35" pos="7 0 0" contype="2" conaffinity="0" rgba="0.3 0.2 0.15 1" mass="0.0001"/>
            <site name="foot_L3" size="0.1" pos="7 0 0"/>
          </body>
        </body>
      </body>
      <body name="coxa_R2" pos="1.5 -2.2 -1.8" quat="0.688355 0 0 -0.725374">
        <joint name="coxa_R2" range="-1.0472 1.0472" armature="0.5" damping="954.792" limited="true"/>
        <geom name="coxa_R2" size="0.45 0.7" pos="0.7 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00166667"/>
        <body name="femur_R2" pos="1.4 0 0">
          <joint name="femur_R2" range="-0.698132 1.5708" armature="0.5" damping="862.772" axis="0 -1 0" limited="true"/>
          <geom name="femur_R2" size="0.35 2.5" pos="2.5 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00595238"/>
          <body name="tibia_R2" pos="5 0 0">
            <joint name="tibia_R2" range="0 2.79253" armature="0.5" damping="663.033" axis="0 1 0" limited="true"/>
            <geom name="tibia_R2" size="0.25 2.75" pos="2.75 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00654762"/>
            <geom name="foot_R2" size="0.35" pos="5.5 0 0" contype="2" conaffinity="0" rgba="0.3 0.2 0.15 1" mass="0.0001"/>
            <site name="foot_R2" size="0.1" pos="5.5 0 0"/>
          </body>
        </body>
      </body>
      <body name="coxa_R3" pos="-1.2 -2.6 -1.8" quat="0.446198 0 0 -0.894934">
        <joint name="coxa_R3" range="-1.0472 1.0472" armature="0.5" damping="1081.13" limited="true"/>
        <geom name="coxa_R3" size="0.45 0.8" pos="0.8 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00155251"/>
        <body name="femur_R3" pos="1.6 0 0">
          <joint name="femur_R3" range="-0.698132 1.5708" armature="0.5" damping="965.566" axis="0 -1 0" limited="true"/>
          <geom name="femur_R3" size="0.35 3" pos="3 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00582192"/>
          <body name="tibia_R3" pos="6 0 0">
            <joint name="tibia_R3" range="0 2.79253" armature="0.5" damping="683.055" axis="0 1 0" limited="true"/>
            <geom name="tibia_R3" size="0.25 3.5" pos="3.5 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.12 0.09 0.07 1" mass="0.00679224"/>
            <geom name="foot_R3" size="0.35" pos="7 0 0" contype="2" conaffinity="0" rgba="0.3 0.2 0.15 1" mass="0.0001"/>
            <site name="foot_R3" size="0.1" pos="7 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="coxa_L1" joint="coxa_L1" ctrlrange="-1.0472 1.0472" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="femur_L1" joint="femur_L1" ctrlrange="-0.698132 1.5708" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="tibia_L1" joint="tibia_L1" ctrlrange="0 2.79253" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="coxa_L2" joint="coxa_L2" ctrlrange="-1.0472 1.0472" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="femur_L2" joint="femur_L2" ctrlrange="-0.698132 1.5708" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="tibia_L2" joint="tibia_L2" ctrlrange="0 2.79253" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="coxa_L3" joint="coxa_L3" ctrlrange="-1.0472 1.0472" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="femur_L3" joint="femur_L3" ctrlrange="-0.698132 1.5708" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="tibia_L3" joint="tibia_L3" ctrlrange="0 2.79253" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="coxa_R1" joint="coxa_R1" ctrlrange="-1.0472 1.0472" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="femur_R1" joint="femur_R1" ctrlrange="-0.698132 1.5708" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="tibia_R1" joint="tibia_R1" ctrlrange="0 2.79253" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="coxa_R2" joint="coxa_R2" ctrlrange="-1.0472 1.0472" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="femur_R2" joint="femur_R2" ctrlrange="-0.698132 1.5708" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="tibia_R2" joint="tibia_R2" ctrlrange="0 2.79253" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="coxa_R3" joint="coxa_R3" ctrlrange="-1.0472 1.0472" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="femur_R3" joint="femur_R3" ctrlrange="-0.698132 1.5708" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
    <general name="tibia_R3" joint="tibia_R3" ctrlrange="0 2.79253" ctrllimited="true" forcelimited="true" forcerange="-100000 100000" input="pos" biastype="affine" gainprm="200000" biasprm="0 -200000"/>
  </actuator>

  <keyframe>
    <key name="stand" qpos="0 0 4 1 0 0 0 -0.0444885 0.500572 1.47469 -0.0444885 0.500572 1.47469 0.00385427 0.345309 1.04513 0.00227071 0.673504 1.59898 0.00385427 0.345309 1.04513 0.00227071 0.673504 1.59898" ctrl="-0.0444885 0.500572 1.47469 0.00385427 0.345309 1.04513 0.00227071 0.673504 1.59898 -0.0444885 0.500572 1.47469 0.00385427 0.345309 1.04513 0.00227071 0.673504 1.59898"/>
  </keyframe>
</mujoco>
