<!-- Lab scene for the ATC rig: floor, light, cameras. The crane itself is in crane.xml. -->
<mujoco model="atc_scene">
  <include file="crane.xml"/>

  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.8"/>

  <statistic center="1.79 0.27 0.9" extent="2.2"/>

  <visual>
    <!-- Software GL (Mesa llvmpipe) headless: no MSAA and a small shadow map keep a frame ~45 ms. -->
    <quality offsamples="0" shadowsize="1024"/>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="-90" elevation="-15" offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.55 0.7 0.85" rgb2="0.95 0.95 0.97"
             width="256" height="256"/>
    <texture type="2d" name="floor" builtin="checker" mark="edge" rgb1="0.78 0.78 0.76"
             rgb2="0.7 0.7 0.68" markrgb="0.5 0.5 0.5" width="300" height="300"/>
    <material name="floor" texture="floor" texuniform="true" texrepeat="4 4" reflectance="0.05"/>
  </asset>

  <worldbody>
    <light name="sun" pos="1.8 -2 4" dir="0 0.45 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="1"
          conaffinity="1"/>
    <camera name="side" pos="1.79 -3.6 1.45" xyaxes="1 0 0 0 0.25 1" fovy="45"/>
    <camera name="follow" mode="targetbody" target="container" pos="1.79 -2.4 2.2"/>
  </worldbody>
</mujoco>
