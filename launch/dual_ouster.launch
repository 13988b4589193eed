<launch>
  <!-- Two Ouster OS0-128 on one vehicle (as on the paper's forklift): one nodelet manager, one
       hfsd/FreeSpaceNodelet per sensor in namespaces front/ and rear/, both targeting
       base_link, and one hfsd/GridFusionNodelet fusing their free_space_grid into
       /free_space_grid (occupied over free over unknown). Without front_data/rear_data each
       sensor replays the simulated scene. -->
  <arg name="scene" default="yard" doc="simulated scene: hall | yard | flat | dock | hall_pit | trail"/>
  <arg name="front_data" default="sim" doc="PCD/.bin file or directory for the front sensor; sim: the simulated scene"/>
  <arg name="rear_data" default="sim" doc="same for the rear sensor"/>
  <arg name="rate" default="5" doc="clouds per second per sensor"/>
  <arg name="manager" default="lidar_manager" doc="name of the nodelet manager started for both sensors"/>
  <arg name="log_clouds" default="false" doc="the detectors log one line per cloud"/>
  <arg name="max_age" default="0.5" doc="s: an input grid older than this, relative to the one just in, is left out of the fused grid"/>
  <arg name="grid_frame" default="base_link" doc="frame of the fused grid (e.g. odom, if tf has it)"/>
  <arg name="bond" default="true" doc="false: load the nodelets with --no-bond (the manager keeps them if their loader process dies)"/>
  <arg name="rviz" default="false" doc="start rviz with rviz/dual.rviz (both sensors' clouds, the fused grid)"/>

  <!-- HFSD_MANAGER_PREFIX: empty normally; the sanitize test pass preloads ASan through it -->
  <node pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen"
        launch-prefix="$(optenv HFSD_MANAGER_PREFIX)">
    <param name="num_worker_threads" value="4"/>
  </node>

  <group ns="front">
    <node pkg="hfsd" type="hfsd_replay" name="replay" output="screen">
      <!-- "" also simulates -->
      <param name="path" value="$(eval '' if arg('front_data') in ('', 'sim') else arg('front_data'))"/>
      <param name="scene" value="$(arg scene)"/>
      <param name="sim_sensor" value="os0-128"/>
      <param name="frame_id" value="front_os_sensor"/>
      <param name="rate" value="$(arg rate)"/>
      <param name="x" value="1.2"/> <param name="z" value="2.2"/> <param name="pitch" value="0.0"/>
    </node>
    <include file="$(find hfsd)/launch/hfsd.launch">
      <arg name="manager" value="/$(arg manager)"/>
      <arg name="sensor" value="os0-128"/>
      <arg name="log_clouds" value="$(arg log_clouds)"/>
      <arg name="bond" value="$(arg bond)"/>
    </include>
  </group>

  <group ns="rear">
    <node pkg="hfsd" type="hfsd_replay" name="replay" output="screen">
      <param name="path" value="$(eval '' if arg('rear_data') in ('', 'sim') else arg('rear_data'))"/>
      <param name="scene" value="$(arg scene)"/>
      <param name="sim_sensor" value="os0-128"/>
      <param name="frame_id" value="rear_os_sensor"/>
      <param name="rate" value="$(arg rate)"/>
      <param name="x" value="-1.0"/> <param name="z" value="2.2"/> <param name="yaw" value="3.14159265"/>
    </node>
    <include file="$(find hfsd)/launch/hfsd.launch">
      <arg name="manager" value="/$(arg manager)"/>
      <arg name="sensor" value="os0-128"/>
      <arg name="log_clouds" value="$(arg log_clouds)"/>
      <arg name="bond" value="$(arg bond)"/>
    </include>
  </group>

  <!-- One grid for the planner: each detector builds its grid in base_link, centred on the
       vehicle (same cells for both), only while this nodelet listens, i.e. while someone
       subscribes to /free_space_grid. -->
  <node pkg="nodelet" type="nodelet" name="grid_fusion" args="$(eval 'load hfsd/GridFusionNodelet ' + manager + ('' if bond else ' --no-bond'))"
        output="screen">
    <rosparam param="inputs">[front/free_space_grid, rear/free_space_grid]</rosparam>
    <param name="frame" value="$(arg grid_frame)"/>
    <param name="centre_frame" value="base_link"/>
    <param name="grid_resolution" value="0.1"/>
    <param name="grid_size" value="40.0"/>
    <param name="max_age" value="$(arg max_age)"/>
  </node>

  <group if="$(arg rviz)">
    <node ns="front" pkg="hfsd" type="hfsd_label_view" name="label_view">
      <remap from="image" to="labels_color"/>
      <remap from="image_tall" to="labels_color_tall"/>
    </node>
    <node ns="rear" pkg="hfsd" type="hfsd_label_view" name="label_view">
      <remap from="image" to="labels_color"/>
      <remap from="image_tall" to="labels_color_tall"/>
    </node>
    <node pkg="rviz" type="rviz" name="rviz" args="-d $(find hfsd)/rviz/dual.rviz"/>
  </group>
</launch>
