<library path="lib/libhfsd_nodelet">
  <class name="hfsd/FreeSpaceNodelet" type="hfsd::FreeSpaceNodelet" base_class_type="nodelet::Nodelet">
    <description>Free-space (ground) and obstacle detection with height change features.</description>
  </class>
  <class name="hfsd/GridFusionNodelet" type="hfsd::GridFusionNodelet" base_class_type="nodelet::Nodelet">
    <description>Fuses the free_space_grid of several sensors into one grid (occupied over free over unknown).</description>
  </class>
</library>
