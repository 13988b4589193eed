<launch>
  <!-- A pcl_ros nodelet chained on the detector in the same manager (zero-copy): one
       nodelet manager, hfsd/FreeSpaceNodelet, and pcl/VoxelGrid down-sampling `obstacles` into
       `obstacles_voxels` (e.g. for a costmap that wants fewer points). Debian's pcl_ros plugin
       file names lib/libpcl_ros_*, its libraries are in the multiarch folder: see the
       README ("pcl_ros nodelets") for the folder of links the manager needs. -->
  <arg name="manager" default="lidar_manager" doc="name of the nodelet manager started here"/>
  <arg name="points" default="points" doc="input PointCloud2 topic"/>
  <arg name="sensor" default="os0-128" doc="sensor preset for spherical projection (kitti, os0-128, ...)"/>
  <arg name="leaf_size" default="0.2" doc="m, VoxelGrid's cube edge"/>
  <arg name="log_clouds" default="false" doc="the detector logs one line per cloud"/>
  <arg name="bond" default="true" doc="false: load the nodelets with --no-bond (the manager keeps them if their loader process dies)"/>

  <node pkg="nodelet" type="nodelet" name="$(arg manager)" args="manager" output="screen"
        launch-prefix="$(optenv HFSD_MANAGER_PREFIX)">
    <param name="num_worker_threads" value="2"/>
  </node>

  <include file="$(find hfsd)/launch/hfsd.launch">
    <arg name="manager" value="$(arg manager)"/>
    <arg name="points" value="$(arg points)"/>
    <arg name="sensor" value="$(arg sensor)"/>
    <arg name="log_clouds" value="$(arg log_clouds)"/>
    <arg name="bond" value="$(arg bond)"/>
  </include>

  <node pkg="nodelet" type="nodelet" name="voxel_obstacles" args="$(eval 'load pcl/VoxelGrid ' + manager + ('' if bond else ' --no-bond'))" output="screen">
    <remap from="~input" to="obstacles"/>
    <remap from="~output" to="obstacles_voxels"/>
    <param name="leaf_size" value="$(arg leaf_size)"/>
    <param name="filter_field_name" value=""/>
  </node>
</launch>
