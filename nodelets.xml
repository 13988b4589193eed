<library path="lib/libhfsd_nodelet">
  <class name="hfsd/FreeSpaceNodelet" type="hfsd::FreeSpaceNodelet" base_class_type="nodelet::Nodelet">
    <description>Free-space (ground) and obstacle detection with height change features.</description>
  </class>
</library>
