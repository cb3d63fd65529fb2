<!--
  Automated transfer crane (ATC) lab rig of Suh et al., Sec. 6.1: W3580 x D540 x H1640 mm frame,
  W600 x D240 x H130 mm container.

  The joint chain gives exactly the paper's generalised coordinates q = (x, y, l, theta_x, theta_y)
  of Eqs. 1-3, one joint each and in that meaning:
    travel   (slide, world x)  -> x        gantry travel along the 3.58 m rig
    traverse (slide, world y)  -> y        trolley traverse across the 0.54 m span
    sway_x   (hinge, axis -y)  -> theta_x  swing projected on the trolley x-z plane
    sway_y   (hinge, axis +x)  -> theta_y  swing out of that plane (inner hinge)
    hoist    (slide, rope dir) -> l        rope length, pivot to container top (ref = qpos = l)
  so the rope end sits at (x + l sin(theta_x) cos(theta_y), y + l sin(theta_y),
  -l cos(theta_x) cos(theta_y)) relative to the pivot, which is Eqs. 1-3.

  Numbers here are the `paper` preset; twin/model.py rewrites masses, damping, armature, limits
  and sizes from a validated CraneConfig, so this file is the geometry and the structure.
-->
<mujoco model="atc_crane">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="crane">
      <joint damping="0" armature="0"/>
      <geom contype="0" conaffinity="0" group="1"/>
      <motor ctrllimited="true"/>
      <default class="frame">
        <geom type="box" mass="0" rgba="0.35 0.38 0.42 1"/>
      </default>
      <default class="drive_structure">
        <geom type="box" rgba="0.95 0.75 0.1 1"/>
      </default>
      <default class="container">
        <geom type="box" contype="1" conaffinity="1" group="2" rgba="0.1 0.35 0.7 1"/>
      </default>
      <default class="rope">
        <site size="0.005" group="3" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="rig" childclass="crane">
      <!-- Static frame: four legs and two rails; visual only (mass 0, no contacts). -->
      <geom name="leg_00" class="frame" size="0.02 0.02 0.82" pos="0 0 0.82"/>
      <geom name="leg_10" class="frame" size="0.02 0.02 0.82" pos="3.58 0 0.82"/>
      <geom name="leg_01" class="frame" size="0.02 0.02 0.82" pos="0 0.54 0.82"/>
      <geom name="leg_11" class="frame" size="0.02 0.02 0.82" pos="3.58 0.54 0.82"/>
      <geom name="rail_0" class="frame" size="1.81 0.02 0.02" pos="1.79 0 1.66"/>
      <geom name="rail_1" class="frame" size="1.81 0.02 0.02" pos="1.79 0.54 1.66"/>
    </body>

    <body name="gantry" pos="0 0 1.64" childclass="crane">
      <joint name="travel" type="slide" axis="1 0 0" range="0.35 3.23"/>
      <geom name="gantry_beam" class="drive_structure" size="0.03 0.30 0.02" pos="0 0.27 0.04"
            mass="1e-6"/>
      <body name="trolley">
        <joint name="traverse" type="slide" axis="0 1 0" range="0.15 0.39"/>
        <geom name="trolley" class="drive_structure" size="0.08 0.06 0.03" pos="0 0 0"
              mass="4.2"/>
        <site name="rope_top" class="rope" pos="0 0 -0.03"/>
        <body name="sway_x_link" pos="0 0 -0.03">
          <joint name="sway_x" type="hinge" axis="0 -1 0"/>
          <!-- Links that only carry a hinge: MuJoCo needs mass > 0; this one is negligible. -->
          <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-9 1e-9 1e-9"/>
          <body name="sway_y_link">
            <joint name="sway_y" type="hinge" axis="1 0 0"/>
            <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-9 1e-9 1e-9"/>
            <body name="container" pos="0 0 -1.0">
              <joint name="hoist" type="slide" axis="0 0 -1" ref="1.0" range="0.25 1.35"/>
              <site name="rope_end" class="rope" pos="0 0 0"/>
              <site name="container_center" class="rope" pos="0 0 -0.065"/>
              <geom name="container" class="container" size="0.30 0.12 0.065" pos="0 0 -0.065"
                    mass="10"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <spatial name="rope" width="0.004" rgba="0.1 0.1 0.1 1">
      <site site="rope_top"/>
      <site site="rope_end"/>
    </spatial>
  </tendon>

  <actuator>
    <!-- Generalised forces of Eqs. 8-10; positive f_l pays the rope out. -->
    <motor name="f_x" class="crane" joint="travel" gear="1" ctrlrange="-40 40"/>
    <motor name="f_y" class="crane" joint="traverse" gear="1" ctrlrange="-40 40"/>
    <motor name="f_l" class="crane" joint="hoist" gear="1" ctrlrange="-300 300"/>
  </actuator>

  <keyframe>
    <!-- qpos order: travel, traverse, sway_x, sway_y, hoist. Hoist force holds 10 kg at rest. -->
    <key name="home" qpos="0.5 0.27 0 0 1.0" ctrl="0 0 -98"/>
  </keyframe>
</mujoco>
