<launch>
  <!-- hfsd.launch for robots that leave the road (yard tractors, agricultural and forestry
       robots, campus rovers): grass and soil are drivable in the grid, bumpier ground is
       walked with a larger height tolerance (no 0.14 m pallets to take for ground), a deeper
       step counts as a drop. Every other argument as hfsd.launch. -->
  <arg name="manager" default="own" doc="nodelet manager to load into; own: start one"/>
  <arg name="name" default="hfsd" doc="nodelet name (its private parameters live under it)"/>
  <arg name="points" default="points" doc="input PointCloud2 topic"/>
  <arg name="target_frame" default="base_link" doc="vehicle frame, z up"/>
  <arg name="sensor" default="os1-64" doc="sensor preset (os1-64, os0-128, vlp32c, pandar64, ...)"/>
  <arg name="grid_terrain" default="free" doc="what grass and soil cells become in free_space_grid: free | cost | not_free"/>
  <arg name="grid_terrain_cost" default="50" doc="the cell value of terrain with grid_terrain cost (1-99)"/>
  <arg name="height_tolerance" default="0.15" doc="m; rule (b)'s height tolerance (0.10 on roads and in halls, where pallets are 0.14 m high)"/>
  <arg name="grid_drop_height" default="0.30" doc="m; a ground edge deeper than this is a drop (ditches, banks)"/>

  <include file="$(find hfsd)/launch/hfsd.launch">
    <arg name="manager" value="$(arg manager)"/>
    <arg name="name" value="$(arg name)"/>
    <arg name="points" value="$(arg points)"/>
    <arg name="target_frame" value="$(arg target_frame)"/>
    <arg name="sensor" value="$(arg sensor)"/>
  </include>
  <!-- Set after the included parameter file: these win. -->
  <rosparam subst_value="true" ns="$(arg name)">
    grid_terrain: $(arg grid_terrain)
    grid_terrain_cost: $(arg grid_terrain_cost)
    height_tolerance: $(arg height_tolerance)
    grid_drop_height: $(arg grid_drop_height)
  </rosparam>
</launch>
