<mujoco model="nao_scale scene">
  <include file="nao_scale.xml"/>
  <statistic center="0 0 0.2" extent="0.6"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>
  <asset>
    <texture type="2d" name="groundplane" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.2 0.25 0.3" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texrepeat="5 5" reflectance="0.1"/>
  </asset>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1" directional="true"/>
    <!-- The floor collides with soles (1) and body geoms (2). -->
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane" contype="1" conaffinity="3"/>
  </worldbody>
</mujoco>
