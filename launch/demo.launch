<launch>
  <!-- hfsd_replay -> hfsd/FreeSpaceNodelet (own manager) -> hfsd_demo_monitor (bird's-eye PNG),
       optionally rviz. Without data:= it replays a simulated scene (hfsd_sim), with data:= a
       KITTI .bin / PCD file or a directory of them. -->
  <arg name="bond" default="true" doc="false: load the nodelets with --no-bond (the manager keeps them if their loader process dies)"/>
  <arg name="scene" default="hall" doc="simulated scene: hall | yard | flat | dock | hall_pit | trail"/>
  <arg name="sim_sensor" default="os0-128" doc="simulated sensor: os0-128 | os1-128 | os0-64 | hdl64 | vlp16"/>
  <arg name="sim_frames" default="3" doc="distinct simulated clouds, 1 m apart along x (hfsd_replay sim_step)"/>
  <arg name="data" default="sim" doc="file or directory of .bin / .pcd clouds; sim: the simulated scene"/>
  <!-- data:="" simulates too -->
  <arg name="sensor" default="$(eval 'kitti' if arg('data') not in ('', 'sim') else arg('sim_sensor'))"
       doc="detector sensor preset (used for unorganized clouds)"/>
  <arg name="frame_id" default="$(eval 'velodyne' if arg('data') not in ('', 'sim') else 'os_sensor')" doc="frame of the replayed clouds"/>
  <arg name="x" default="0.0" doc="sensor x in base_link, m"/> <arg name="y" default="0.0" doc="sensor y in base_link, m"/>
  <arg name="z" default="$(eval 1.73 if arg('data') not in ('', 'sim') else 1.8)" doc="sensor height above base_link, m"/>
  <arg name="roll" default="0.0" doc="sensor roll in base_link, rad"/>
  <arg name="pitch" default="0.0" doc="sensor pitch in base_link, rad"/>
  <arg name="yaw" default="0.0" doc="sensor yaw in base_link, rad"/>
  <arg name="rate" default="5" doc="clouds per second"/>
  <arg name="monitor" default="true" doc="run hfsd_demo_monitor"/>
  <arg name="out_dir" default="$(env PWD)/demo_out" doc="where the monitor writes PNGs"/>
  <arg name="prefix" default="$(eval 'data' if arg('data') not in ('', 'sim') else arg('scene'))" doc="PNG name"/>
  <arg name="numbered" default="$(eval arg('data') not in ('', 'sim'))" doc="one PNG per cloud (data) or one per run (scenes)"/>
  <arg name="log_clouds" default="true" doc="the detector logs one line per cloud"/>
  <arg name="config" default="$(find hfsd)/config/hfsd.yaml" doc="detector parameter file"/>
  <arg name="rviz" default="false" doc="start rviz with rviz_config"/>
  <arg name="clouds" default="$(eval 0 if arg('rviz') else 5)" doc="the monitor ends the launch after this many clouds; 0 = never (the default with rviz)"/>
  <arg name="method" default="local" doc="detector method: local | paper"/>
  <arg name="rviz_config" default="hfsd.rviz" doc="rviz/ file: hfsd.rviz (points, grid, boxes) or grid.rviz (the planner's view from above)"/>

  <!-- required: a replay that fails (e.g. scene:=mall) ends the launch with its message
       instead of leaving the monitor waiting for clouds. -->
  <node pkg="hfsd" type="hfsd_replay" name="replay" output="screen" required="true">
    <param name="path" value="$(eval '' if arg('data') in ('', 'sim') else arg('data'))"/>
    <param name="scene" value="$(arg scene)"/>
    <param name="sim_sensor" value="$(arg sim_sensor)"/>
    <param name="sim_frames" value="$(arg sim_frames)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="frame_id" value="$(arg frame_id)"/>
    <param name="x" value="$(arg x)"/> <param name="y" value="$(arg y)"/> <param name="z" value="$(arg z)"/>
    <param name="roll" value="$(arg roll)"/> <param name="pitch" value="$(arg pitch)"/> <param name="yaw" value="$(arg yaw)"/>
  </node>

  <include file="$(find hfsd)/launch/hfsd.launch">
    <arg name="sensor" value="$(arg sensor)"/>
    <arg name="method" value="$(arg method)"/>
    <arg name="log_clouds" value="$(arg log_clouds)"/>
    <arg name="config" value="$(arg config)"/>
    <arg name="bond" value="$(arg bond)"/>
  </include>

  <!-- Not required: after its summary (or a failure) the monitor ends the launch itself, as
       Ctrl-C would (end_launch), so a normal end prints no "REQUIRED process has died". -->
  <node if="$(arg monitor)" pkg="hfsd" type="hfsd_demo_monitor" name="monitor" output="screen">
    <param name="clouds" value="$(arg clouds)"/>
    <param name="end_launch" value="$(eval arg('clouds') != 0)"/>
    <param name="out_dir" value="$(arg out_dir)"/>
    <param name="prefix" value="$(arg prefix)"/>
    <param name="numbered" value="$(arg numbered)"/>
  </node>

  <!-- rviz: relative topics (this namespace); the label image shown as a taller copy -->
  <node if="$(arg rviz)" pkg="hfsd" type="hfsd_label_view" name="label_view">
    <remap from="image" to="labels_color"/>
    <remap from="image_tall" to="labels_color_tall"/>
  </node>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find hfsd)/rviz/$(arg rviz_config)"/>
</launch>
