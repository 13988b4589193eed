// Built only when Debian's pcl_ros (libpcl-ros-dev) is missing: the rostests that need it
// (pcl_chain.test, extract_indices.test) are not built, and these stand for them, so that the
// closing count of scripts/test.sh shows them as skipped, with the reason.
#include <gtest/gtest.h>

#ifndef HFSD_SKIP_REASON
#define HFSD_SKIP_REASON "pcl_ros is missing"
#endif

TEST(PclRos, PclChainVoxelGridInTheDetectorsManager) {
  GTEST_SKIP() << HFSD_SKIP_REASON << ": pcl_chain.test not built";
}

TEST(PclRos, ExtractIndicesGivesTheGroundCloud) {
  GTEST_SKIP() << HFSD_SKIP_REASON << ": extract_indices.test not built";
}
