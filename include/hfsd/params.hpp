// Parameters of the free-space detector, defaults = the paper's values.
#pragma once

#include <string>
#include <vector>

namespace hfsd {

/// How the range image I_xyz is formed from the cloud.
enum class ProjectionMode {
  Auto,       ///< organized (height > 1) clouds are used as they are, others projected
  Organized,  ///< the cloud is the image (error if height == 1)
  Spherical,  ///< always project with the K matrix (organized clouds are flattened)
};

/// Where the row of an unorganized point comes from in the spherical projection.
enum class RowSource {
  Inclination,  ///< the K matrix: v = theta / delta_theta + c_theta (the paper)
  FiringOrder,  ///< the ring index recovered from the point order (KITTI: laser by laser,
                ///< each ring one azimuth sweep starting straight ahead); error if the ring
                ///< count differs from `rows`
  Auto,         ///< firing order when the recovered ring count equals `rows`, else inclination
};

/// Detector configuration (the value of the `method` parameter).
enum class Method {
  Paper,  ///< the paper's H-FSD exactly: normal threshold + one global k-sigma height filter
  Local,  ///< height continuity walked outward along each image column (local ground height)
};

/// Vertical/horizontal geometry of a spinning LiDAR, used to build the K matrix.
struct SensorModel {
  int rows = 64;              ///< image height h (number of beams)
  int cols = 2048;            ///< image width w (azimuth increments)
  float fov_up_deg = 2.0F;    ///< inclination of the top edge of row 0, degrees above the xy-plane
  float fov_down_deg = -24.9F;  ///< inclination of the bottom edge of the last row
};

/// Names accepted by sensorPreset(): kitti (HDL-64E), hdl64, vlp16, os0-32, os0-64, os0-128,
/// os1-32, os1-64, os1-128, os2-32, os2-64, os2-128.
std::vector<std::string> sensorPresetNames();

/// The sensor model of a preset; throws InvalidInput naming the unknown preset.
SensorModel sensorPreset(const std::string& name);

struct Params {
  Method method = Method::Paper;

  // --- range image (paper: Spherical Projection) ---
  ProjectionMode projection = ProjectionMode::Auto;
  /// Organized input whose rows are firings and columns are lasers (velodyne_pointcloud's
  /// organized output): the image is the transpose of the cloud.
  bool organized_transposed = false;
  SensorModel sensor;  ///< used for spherical projection; default KITTI HDL-64E
  RowSource row_source = RowSource::Inclination;  ///< rows of projected points
  float min_range = 0.0F;    ///< m; returns closer than this are invalid (no return)
  float max_range = 300.0F;  ///< m; returns farther than this are invalid

  // --- height change features (paper eq. 7, 8) ---
  float normal_z_min = 0.90F;  ///< lower bound of cos(gamma) for the set V
  float sigma_factor = 1.0F;   ///< k in |z - mu_V| < k sigma_V

  // --- method local: walk each image column from the vehicle outward (bottom row first) ---
  // A pixel is ground when its height continues the last ground pixel of its column:
  //   |dz| <= tight_tolerance + 0.02 * dd                         (any normal), or
  //   |dz| <= height_tolerance + tolerance_slope * dd, normal missing or |n_z| >= local_normal_z_min, or
  //   |dz| <= step_height + tolerance_slope * dd and |n_z| >= step_normal_z_min  (curbs, sidewalks)
  // with dz the height difference to the expected ground height (the last ground pixel,
  // continued with the tracked slope) and dd the horizontal distance beyond it.
  float ground_height = 0.0F;        ///< m; ground height at the vehicle in the target frame
  float tight_tolerance = 0.05F;     ///< m
  float height_tolerance = 0.10F;    ///< m
  float tolerance_slope = 0.05F;     ///< m of tolerance per m of horizontal distance
  float local_normal_z_min = 0.80F;  ///< relaxed cos(gamma) bound of the second rule
  float step_height = 0.20F;         ///< m; largest step onto a flat surface (curb)
  float step_normal_z_min = 0.95F;   ///< cos(gamma) bound for a flat surface behind a step
  float max_slope = 0.25F;           ///< largest ground slope tracked (rise over run); 0 = no tracking
  float reflection_depth = 0.50F;    ///< m; points this far below the expected ground are
                                     ///< invalid (wet-floor reflections); 0 = keep them

  /// Keep the unit normals in the target frame as an image (Result::normals, for display).
  bool keep_normals = true;
};

/// Returns an empty string when the parameters are usable, else what is wrong.
std::string checkParams(const Params& p);
/// Throws InvalidInput with checkParams' message.
void validateParams(const Params& p);

const char* toString(Method m);
const char* toString(ProjectionMode m);
/// Parse "paper"; throws InvalidInput listing the accepted names.
Method parseMethod(const std::string& s);
/// Parse "auto" / "organized" / "spherical"; throws InvalidInput.
ProjectionMode parseProjection(const std::string& s);
const char* toString(RowSource s);
/// Parse "inclination" / "firing_order" / "auto"; throws InvalidInput.
RowSource parseRowSource(const std::string& s);

}  // namespace hfsd
