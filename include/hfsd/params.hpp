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

/// Detector configuration (the value of the `method` parameter).
enum class Method {
  Paper,  ///< the paper's H-FSD exactly: normal threshold + one global k-sigma height filter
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
  float min_range = 0.0F;    ///< m; returns closer than this are invalid (no return)
  float max_range = 300.0F;  ///< m; returns farther than this are invalid

  // --- height change features (paper eq. 7, 8) ---
  float normal_z_min = 0.90F;  ///< lower bound of cos(gamma) for the set V
  float sigma_factor = 1.0F;   ///< k in |z - mu_V| < k sigma_V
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

}  // namespace hfsd
