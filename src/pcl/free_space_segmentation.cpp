// Explicit instantiations of hfsd::FreeSpaceSegmentation for the common point types, so users
// of these types link libhfsd_pcl instead of compiling the templates.
#include "hfsd/pcl/free_space_segmentation.h"
#include "hfsd/pcl/impl/free_space_segmentation.hpp"

// PCL precompiles PCLBase for its own types only.
template class pcl::PCLBase<hfsd::PointOuster>;

namespace hfsd {
template class FreeSpaceSegmentation<pcl::PointXYZ>;
template class FreeSpaceSegmentation<pcl::PointXYZI>;
template class FreeSpaceSegmentation<pcl::PointXYZRGB>;
template class FreeSpaceSegmentation<pcl::PointXYZL>;
template class FreeSpaceSegmentation<pcl::PointNormal>;
template class FreeSpaceSegmentation<PointOuster>;
}  // namespace hfsd
