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
  Auto,         ///< the ring field when the cloud has one and every ring is a row, else firing
                ///< order when the recovered ring count equals `rows`, else inclination
  Ring,         ///< the cloud's `ring` field (error if it has none): ring 0 is the lowest beam
                ///< (velodyne_pointcloud) or the highest (Hesai, Ouster), whichever the data show;
                ///< points whose ring is no row (>= rows, negative, NaN) are invalid
};

/// Detector configuration (the value of the `method` parameter). `paper` with
/// row_source inclination reproduces the paper's K-matrix discretisation exactly.
enum class Method {
  Paper,  ///< the paper's H-FSD exactly: normal threshold + one global k-sigma height filter
  Local,  ///< height continuity walked outward along each image column (local ground height)
};

/// Vertical/horizontal geometry of a spinning LiDAR, used to build the K matrix.
struct SensorModel {
  int rows = 64;                ///< image height h (number of beams)
  int cols = 2048;              ///< image width w (azimuth increments)
  float fov_up_deg = 2.0F;      ///< inclination of the top edge of row 0, degrees above the xy-plane
  float fov_down_deg = -24.9F;  ///< inclination of the bottom edge of the last row
  /// Unevenly spaced beams: the elevation of each row's beam in degrees, row 0 the highest
  /// (strictly falling, `rows` of them). A projected point goes to the row of the nearest
  /// beam instead of the uniform K-matrix row. Empty: the K matrix's uniform rows.
  std::vector<float> beam_elevation_deg;
};

/// Names accepted by sensorPreset(): kitti (HDL-64E), hdl64, vlp16, os0-32, os0-64, os0-128,
/// os1-32, os1-64, os1-128, os2-32, os2-64, os2-128, and with beam tables pandar64,
/// pandar40p (Hesai), vlp32c, hdl32 (Velodyne), os1-32-g (Ouster OS1-32, gradient beam spacing).
std::vector<std::string> sensorPresetNames();

/// The sensor model of a preset; throws InvalidInput naming the unknown preset.
SensorModel sensorPreset(const std::string& name);

struct Params {
  Method method = Method::Local;

  // --- range image (paper: Spherical Projection) ---
  ProjectionMode projection = ProjectionMode::Auto;
  /// Organized input whose rows are firings and columns are lasers (velodyne_pointcloud's
  /// organized output): the image is the transpose of the cloud.
  bool organized_transposed = false;
  SensorModel sensor;                      ///< used for spherical projection; default KITTI HDL-64E
  RowSource row_source = RowSource::Auto;  ///< rows of projected points
  float min_range = 0.0F;                  ///< m; returns closer than this are invalid (no return)
  float max_range = 300.0F;                ///< m; returns farther than this are invalid
  /// Largest cloud (width x height points) detect() accepts; a larger one is refused with its
  /// claimed size before anything is allocated (the buffers take about 30 bytes per point).
  int max_points = 1 << 22;

  // --- height change features (paper eq. 7, 8) ---
  float normal_z_min = 0.90F;  ///< lower bound of cos(gamma) for the set V
  float sigma_factor = 1.0F;   ///< k in |z - mu_V| < k sigma_V

  // --- method local: walk each image column from the vehicle outward (bottom row first) ---
  // A pixel is ground when its height continues the last ground pixel of its column, with
  // dz the height difference to that pixel and dd the horizontal distance beyond it:
  //   (a) |dz| <= tight_tolerance + min(0.02 dd, 0.1)            whatever the normal, or
  //   (b) -(height_tolerance + down_slope dd) <= dz <= height_tolerance + tolerance_slope dd,
  //       normal missing or |n_z| >= local_normal_z_min, or
  //   (c) |dz| <= step_height + tolerance_slope dd and |n_z| >= step_normal_z_min   (curbs)
  // (a) and (b) also need a plausible gradient, |dz| <= height_noise + max_gradient dd, unless
  // the normal points up: a wall climbed ring by ring rises with no horizontal progress.
  // A jump up that only (b) or (c) accepted opens a tentative surface; it stays ground only
  // when it extends min_step_surface m (a sidewalk, the floor behind a rack), and, when it
  // ends in a step back down to where it started, 1.6 m (longer than a pallet's diagonal);
  // else it is an obstacle (a pallet top, a wall foot seen across a gap).
  // After the walk, the neighbourhood agrees (neighbour_band > 0): per row, blocks of 16
  // columns average the heights of the walk's ground pixels; an obstacle pixel from
  // neighbour_band below to half of it above the mean over the 3 x 3 blocks around its own
  // (at least 8 ground pixels), whose column neighbour above or below continues it at a
  // plausible gradient (height_noise + max_gradient per m), becomes ground: a column that
  // lost its ground (an outlier taken as ground, rough terrain) is corrected by its
  // neighbours. Obstacles decided by a step run (a pallet top) stay obstacles. Then a ground
  // pixel under a vertical face (the pixel above it an obstacle within 0.1 m of its
  // horizontal distance and at least 0.05 m higher, the pixel itself not below that mean)
  // becomes an obstacle: the foot of a wall, a fence or a car side.
  float ground_height = 0.0F;        ///< m; ground height at the vehicle in the target frame
  float ground_search = 1.0F;        ///< m; estimate the ground height within +- this of
                                     ///< ground_height per cloud (0 = trust ground_height)
  float tight_tolerance = 0.05F;     ///< m
  float height_tolerance = 0.10F;    ///< m
  float tolerance_slope = 0.05F;     ///< m of tolerance per m of horizontal distance (slopes, far rings)
  float down_slope = 0.15F;          ///< m of rule (b)'s tolerance below the last ground pixel per m
                                     ///< of horizontal distance (downhill, a lower road behind an
                                     ///< occlusion); also grows reflection_depth. = tolerance_slope:
                                     ///< the symmetric rule
  float local_normal_z_min = 0.80F;  ///< relaxed cos(gamma) bound of rule (b)
  float step_height = 0.25F;         ///< m; largest step onto a flat surface (curb)
  float step_normal_z_min = 0.95F;   ///< cos(gamma) bound for a flat surface behind a step
  float min_step_surface = 1.0F;     ///< m; smallest extent of a surface reached by a jump up
  float max_gradient = 0.35F;        ///< rise over run allowed from the last ground pixel
  float height_noise = 0.03F;        ///< m; height noise allowed with no horizontal progress
  float stencil_range_ratio = 1.5F;  ///< a normal is trusted only when the ranges in its 3x3
                                     ///< stencil stay within this ratio (no depth jump); 0 = off
  float reflection_depth = 0.50F;    ///< m; points this far (+ down_slope per m of horizontal
                                     ///< distance) below the last ground are invalid (wet-floor
                                     ///< reflections); 0 = keep them as obstacles
  float neighbour_band = 0.12F;      ///< m; an obstacle pixel this close to the mean height of
                                     ///< the walk's ground around it becomes ground (see above);
                                     ///< 0 = off (and no wall-foot check either)

  // --- method local: the ground's surface (kGround paved, kTerrain rough or unpaved) ---
  // Per image row and group of columns (about 0.7 degrees of azimuth), two cues over a
  // window of 3 rows x 5 groups: the roughness, the mean of |z(c-k) - 2 z(c) + z(c+k)| / 2
  // over ground pixels whose ring neighbours k columns away (about 0.35 degrees) are ground
  // too (capped at 5 terrain_roughness each: a curb's edge is not texture), and the relative
  // intensity, the window's mean ground intensity over the mean of the ground within
  // terrain_reference_range of the vehicle (the surface it stands on), so any intensity scale
  // works. The window's ground is terrain when
  //   roughness * relative_intensity^terrain_intensity_power > terrain_roughness.
  // Without an intensity field (or terrain_intensity_power 0) the roughness alone decides.
  bool terrain_class = true;              ///< false: every ground pixel stays kGround
  float terrain_roughness = 0.008F;       ///< m; see above
  int terrain_intensity_power = 2;        ///< exponent of the relative intensity (0: not used)
  float terrain_reference_range = 10.0F;  ///< m; horizontal distance of the ground the intensity is relative to
  /// m; rough ground the column walk rejected: an obstacle pixel within this height of its
  /// window's mean ground height, rough along its ring, not beside a raised flat obstacle and
  /// on a surface no steeper than 45 degrees along its column becomes kTerrain (0: off).
  float terrain_rough_height = 0.12F;
  /// m per m; steep ground the column walk rejected (a grass bank): an obstacle pixel that
  /// continues its column's last ground or terrain pixel (at most 3 m before it) on a sloped
  /// surface facing up (|n_z| 0.8-0.98), rising from it no more than this per m, not the foot
  /// of a vertical face, becomes kTerrain, never paved (0: off; src/core/slope_terrain.cpp).
  float terrain_slope = 0.8F;

  /// Keep the unit normals in the target frame as an image (Result::normals, for display;
  /// costs about a third of the normal stage).
  bool keep_normals = false;

  /// Bands of rows (columns, points) each stage is split into and run on OpenCV's thread
  /// pool (cv::parallel_for_, cv::getNumThreads() workers); 1: no threading. The labels do
  /// not depend on it. The nearest-range scatter of a spherical projection stays on one thread.
  int threads = 1;
};

/// Largest `threads` checkParams accepts.
constexpr int kMaxThreads = 64;

/// Largest spherical image (rows x cols) checkParams accepts: 16 times a 128 x 2048 sensor.
/// Every pixel costs about 30 bytes of buffers; 4096 x 65536 would ask for 8 GB.
constexpr long kMaxImagePixels = 1L << 22;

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
/// Parse "inclination" / "firing_order" / "auto" / "ring"; throws InvalidInput.
RowSource parseRowSource(const std::string& s);

}  // namespace hfsd
