// A spinning LiDAR cast into a scene: one ray per pixel of the sensor's image, with mount,
// noise, dropouts and mirrored below-floor returns. Pure C++17 + Eigen.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hfsd/params.hpp"
#include "sim/scene.hpp"

namespace hfsd {
namespace sim {

// ------------------------------------------------------------------------------ sensor

enum class Layout {
  Organized,    ///< height = rows, width = cols, no-returns kept as zeros (Ouster driver)
  Unorganized,  ///< height = 1, ring by ring from row 0, no-returns omitted (KITTI)
};

struct SensorSpec {
  std::string name;
  hfsd::SensorModel model;
  Layout layout = Layout::Organized;
};

/// Names accepted by sensorSpec(): hdl64 (alias kitti), os0-128, os1-128, os0-64, vlp16, and
/// the presets with unevenly spaced beams pandar64, pandar40p, vlp32c, hdl32, os1-32-g (the
/// rays follow the preset's beam table; unorganized clouds).
std::vector<std::string> sensorSpecNames();
/// A named sensor; throws std::invalid_argument listing the names.
SensorSpec sensorSpec(const std::string& name);
/// Any spinning sensor: `rows` beams evenly over [fov_down, fov_up] degrees, `cols` azimuths.
SensorSpec customSensor(int rows, int cols, float fov_up_deg, float fov_down_deg, Layout layout);

// ------------------------------------------------------------------------------ simulation

struct SimOptions {
  // sensor mount in base_link (floor at z = 0), degrees applied as yaw * pitch * roll
  float mount_x = 0.0F;
  float mount_y = 0.0F;
  float mount_height = 1.8F;
  float roll_deg = 0.0F;
  float pitch_deg = 0.0F;
  float yaw_deg = 0.0F;
  /// Pose of base_link in the scene frame (drive the vehicle through the scene).
  Eigen::Isometry3f base_to_world = Eigen::Isometry3f::Identity();

  float range_noise_sigma = 0.0F;  ///< m, Gaussian noise along the ray
  float dropout_prob = 0.0F;       ///< probability that a pixel gives no return
  int n_below_floor = 0;           ///< ground returns replaced by mirrored below-floor points
  float max_range = 120.0F;        ///< m; farther hits give no return
  std::uint32_t seed = 1;          ///< all randomness (dropout, noise, reflections)
};

/// One return. No-return points (organized layout only) are all zeros with label 0.
struct SimPoint {
  float x = 0.0F, y = 0.0F, z = 0.0F;  ///< sensor frame, m
  float intensity = 0.0F;              ///< 0..1, reflectivity of the label x incidence
  std::uint16_t ring = 0;              ///< image row (0 = top beam)
  std::uint16_t col = 0;               ///< image column (SphericalProjection convention)
  std::uint32_t range_mm = 0;          ///< Euclidean range, mm (0 = no return)
  std::uint32_t label = kUnlabeled;    ///< SemanticKITTI id
};

struct SimCloud {
  std::uint32_t width = 0, height = 0;
  std::vector<SimPoint> points;                                      ///< row-major, width * height
  Eigen::Isometry3f sensor_to_base = Eigen::Isometry3f::Identity();  ///< sensor -> base_link
  Eigen::Isometry3f base_to_world = Eigen::Isometry3f::Identity();   ///< as simulated
  hfsd::SensorModel model;                                           ///< the beam geometry used

  bool organized() const { return height > 1; }
};

/// sensor -> base_link of the mount options: T(mount) * Rz(yaw) * Ry(pitch) * Rx(roll).
Eigen::Isometry3f sensorToBase(const SimOptions& options);

/// Casts one ray per pixel: direction (cos t cos p, cos t sin p, sin t) with (p, t) from
/// SphericalProjection::pixelToAngles. Deterministic for options.seed.
/// Throws std::invalid_argument on bad options (dropout outside [0, 1], negative sigma...).
SimCloud simulate(const Scene& scene, const SensorSpec& sensor, const SimOptions& options = SimOptions());

}  // namespace sim
}  // namespace hfsd
