<launch>
  <!-- hfsd/FreeSpaceNodelet: subscribes `points` (remap with points:=), publishes ground,
       obstacles (PointCloud2), labels (mono8 0/1/2), labels_color (rgb8), normals (32FC3),
       free_space_grid (nav_msgs/OccupancyGrid), obstacle_clusters (MarkerArray),
       obstacle_clusters_cloud (PointCloud2 with a `cluster` field), labelled (the input
       with `label` and `height` fields), drop_edges (PointCloud2) and ground_indices /
       obstacle_indices (pcl_msgs/PointIndices into the input cloud, its header) in the
       namespace this file is included in (one namespace per sensor); each only while someone
       subscribes. -->
  <arg name="manager" default="own" doc="nodelet manager to load into (e.g. /lidar_manager); own: start one, named after the nodelet + _manager"/>
  <arg name="name" default="hfsd" doc="nodelet name (its private parameters live under it)"/>
  <arg name="points" default="points" doc="input PointCloud2 topic"/>
  <arg name="target_frame" default="base_link" doc="vehicle frame, z up"/>
  <arg name="sensor" default="kitti" doc="sensor preset for spherical projection (kitti, os0-128, ...)"/>
  <arg name="method" default="local" doc="detector method: local (default) or paper"/>
  <arg name="output_frame" default="target" doc="target | sensor: frame of ground/obstacles x/y/z"/>
  <arg name="organized_output" default="false" doc="keep H x W in ground/obstacles (NaN for non-members)"/>
  <arg name="log_clouds" default="false" doc="one info line per processed cloud"/>
  <arg name="grid_frame" default="$(arg target_frame)" doc="frame of free_space_grid (z up, e.g. odom)"/>
  <arg name="config" default="$(find hfsd)/config/hfsd.yaml" doc="parameter file loaded first"/>
  <arg name="num_worker_threads" default="4" doc="threads of the manager we start"/>
  <arg name="output" default="screen" doc="where the manager and nodelet print: screen | log"/>
  <arg name="bond" default="true" doc="true: the manager unloads the nodelet when this loader process dies (nodelet's bond); false: load with --no-bond"/>
  <arg name="mount" default="false" doc="true: publish the sensor mount x y z roll pitch yaw as the static transform target_frame -> sensor_frame; false: another node publishes it"/>
  <arg name="sensor_frame" default="os_sensor" doc="sensor mount: the clouds' frame (header.frame_id)"/>
  <arg name="x" default="0" doc="sensor mount: x of sensor_frame in target_frame, m"/>
  <arg name="y" default="0" doc="sensor mount: y, m"/>
  <arg name="z" default="0" doc="sensor mount: z (height above target_frame), m"/>
  <arg name="roll" default="0" doc="sensor mount: roll about x, rad"/>
  <arg name="pitch" default="0" doc="sensor mount: pitch about y, rad"/>
  <arg name="yaw" default="0" doc="sensor mount: yaw about z, rad"/>

  <!-- manager:="" also means own (as before the default was named) -->
  <arg name="own_manager" value="$(eval arg('manager') in ('', 'own'))"/>
  <arg name="manager_name" value="$(eval arg('name') + '_manager' if arg('manager') in ('', 'own') else arg('manager'))"/>

  <!-- $HFSD_MANAGER_PREFIX runs the manager under a wrapper (gdb, valgrind, or
       "env LD_PRELOAD=libasan.so.8" to load an ASan-built plugin, as the sanitize pass of
       scripts/test.sh does). -->
  <node if="$(arg own_manager)" pkg="nodelet" type="nodelet" name="$(arg manager_name)" args="manager"
        output="$(arg output)" launch-prefix="$(optenv HFSD_MANAGER_PREFIX)">
    <param name="num_worker_threads" value="$(arg num_worker_threads)"/>
  </node>

  <!-- A manager:= that does not exist is reported after 5 s (the loader itself waits silently). -->
  <node unless="$(arg own_manager)" pkg="hfsd" type="hfsd_manager_check" name="$(arg name)_manager_check"
        args="$(arg manager_name)" output="screen"/>

  <!-- The sensor mount (static_transform_publisher takes yaw pitch roll in that order). -->
  <node if="$(arg mount)" pkg="tf2_ros" type="static_transform_publisher"
        name="$(arg name)_mount" args="$(arg x) $(arg y) $(arg z) $(arg yaw) $(arg pitch) $(arg roll) $(arg target_frame) $(arg sensor_frame)"/>

  <node pkg="nodelet" type="nodelet" name="$(arg name)" args="$(eval 'load hfsd/FreeSpaceNodelet ' + manager_name + ('' if bond else ' --no-bond'))"
        output="$(arg output)">
    <remap from="points" to="$(arg points)"/>
    <rosparam file="$(arg config)" command="load"/>
    <param name="method" value="$(arg method)"/>
    <param name="sensor" value="$(arg sensor)"/>
    <param name="target_frame" value="$(arg target_frame)"/>
    <param name="output_frame" value="$(arg output_frame)"/>
    <param name="organized_output" value="$(arg organized_output)"/>
    <param name="log_clouds" value="$(arg log_clouds)"/>
    <param name="grid_frame" value="$(arg grid_frame)"/>
  </node>
</launch>
