<!-- The scene every dancebot robot is checked in: a floor, lights and a fixed camera.
     crates/sim splices the MJCF generated from a robot's URDF and profile into it
     (compiler and option first, the robot's bodies, exclusions and actuators last).
     It loads on its own too: `python -m mujoco.viewer --mjcf sim/scene.xml`. -->
<mujoco model="dancebot-scene">
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.7 0.72 0.75" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.05"/>
  </asset>
  <worldbody>
    <light name="key" pos="0.5 -0.5 2.0" dir="-0.2 0.2 -1" diffuse="0.7 0.7 0.7" castshadow="true"/>
    <geom name="floor" type="plane" size="5 5 0.05" material="grid" friction="1.0 0.02 0.001"/>
    <camera name="front" pos="1.2 0 0.35" xyaxes="0 1 0 -0.25 0 1"/>
  </worldbody>
</mujoco>
