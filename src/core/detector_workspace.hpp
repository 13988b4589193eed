// FreeSpaceDetector's scratch: the buffers its stages reuse from cloud to cloud. No stage
// reads what an earlier cloud left in them (each sizes and fills what it reads), so a copy
// of the detector starts with empty ones. Internal to hfsd_core: the public header only
// names the type.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "hfsd/free_space_detector.hpp"
#include "shared_points.hpp"

namespace hfsd {

struct FreeSpaceDetector::Workspace {
  std::vector<float> col_z_, col_d_, col_run_, col_base_, col_g_, col_flat_;  // per-column state of the local method
  std::vector<std::uint8_t> col_has_run_;                                     // columns with a tentative run to resolve
  std::vector<std::uint8_t> col_open_;                                        // step runs: a run is open / its decision
  std::vector<float> col_lo_, col_hi_;                                        // step runs: extent of the open run
  std::vector<std::int32_t> blk_sum_, blk_cnt_, blk_hsum_, blk_hcnt_,
      blk_zero_;                                 // neighbourhood: ground height sums (mm) per row and block
  std::vector<float> blk_ref_;                   // neighbourhood: 3 x 3 mean ground height per row and block
  std::vector<std::int32_t> blk_mm_, blk_flag_;  // neighbourhood: a row's ground heights (mm), flags, per band
  std::vector<float> ref_c_;                     // neighbourhood: the row's block heights per column
  std::vector<int> row_has_ref_;                 // neighbourhood: blocks of the row with a mean
  std::vector<float> edge_d_;                    // neighbourhood: a row of -1 (no return) beyond the image's edge
  std::vector<std::uint8_t> edge_lab_;           // and its labels (kInvalid)
  cv::Mat ground_z_;            // local: height of each ground pixel, NaN elsewhere, with margins across the seam
  std::vector<float> nan_row_;  // local: a row of ground_z_ beyond the image's edge
  std::vector<std::uint8_t> ground_group_;   // local: per row, 1 where a group of 8 columns has a ground pixel
  std::vector<detail::SharedPoint> shared_;  // projected clouds: the points that share a pixel (RangeImage::n_shared)
  cv::Mat dist_;  // horizontal distance of each pixel in the target frame, -1 where invalid (local method)
  std::vector<std::uint32_t> hist_;  // ground height histogram: bands x copies x (bins + 1)
  // surface class: per row and group of columns, sums of roughness, roughness samples,
  // intensity and ground pixels; per group, whether it is terrain; one row's roughness
  std::vector<float> sg_rough_, sg_nrough_, sg_int_, sg_nint_, sg_ground_;
  std::vector<std::uint8_t> sg_terrain_;
  std::vector<std::uint8_t> s_row_has_ground_;  // surface class: per row, 1 where it has a kGround pixel
  std::vector<float> s_row_v_, s_row_w_, s_row_i_, s_row_g_, s_row_gr_, s_row_ni_, s_row_nn_;
  // rough ground kept as ground: per row and group, sums of ground heights, the window's mean
  // ground height; one row's buffer; per pixel, the raised flat obstacles; per row, the
  // columns [begin, end) of its groups from the first to the last with a mean
  std::vector<float> sg_gz_, sg_mz_, s_row_gz_;
  std::vector<std::uint8_t> s_flat_mask_;
  std::vector<int> s_mean_cols_;
};

}  // namespace hfsd
