// Labelled synthetic LiDAR: analytic scenes, a spinning-sensor ray caster and packing of the
// result into the byte layouts real drivers produce. Pure C++17 + Eigen (no ROS, no PCL), so
// the core can be tested against exact ground truth and every point layout it must accept.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hfsd/cloud_view.hpp"
#include "hfsd/params.hpp"

namespace hfsd {
namespace sim {

/// SemanticKITTI class ids used by the simulator.
enum SemanticLabel : std::uint32_t {
  kUnlabeled = 0,        ///< no return
  kOutlier = 1,          ///< mirrored below-floor returns (wet-floor reflections)
  kCar = 10,             ///< trucks, forklift bodies
  kPerson = 30,
  kRoad = 40,            ///< floor, asphalt
  kSidewalk = 48,        ///< curb tops
  kOtherGround = 49,     ///< ramps, loading-dock platforms
  kBuilding = 50,        ///< walls, racks, ceiling, low walls
  kOtherStructure = 52,  ///< curb sides, retaining walls of raised ground
  kOtherObject = 99,     ///< pallets
};

/// True for the free-space classes of the `hfsd` protocol {40, 44, 48, 49, 60}.
bool isGroundLabel(std::uint32_t label);

// ------------------------------------------------------------------------------ primitives

/// A plane through `point` with unit `normal` (normalised on add). Bounded: only the
/// rectangle |(p - point).axis_u| <= half_u, |(p - point).(normal x axis_u)| <= half_v.
struct Plane {
  Eigen::Vector3f point = Eigen::Vector3f::Zero();
  Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();
  std::uint32_t label = kBuilding;
  bool bounded = false;
  Eigen::Vector3f axis_u = Eigen::Vector3f::UnitX();  ///< in-plane axis (made orthogonal on add)
  float half_u = 0.0F;
  float half_v = 0.0F;
};

/// A box of full extents `size` centred at `centre`, rotated by `yaw_deg` about z.
struct Box {
  Eigen::Vector3f centre = Eigen::Vector3f::Zero();
  Eigen::Vector3f size = Eigen::Vector3f::Ones();
  float yaw_deg = 0.0F;
  std::uint32_t label = kBuilding;
};

/// A vertical cylinder standing on `base` (centre of the bottom disc), caps included.
struct Cylinder {
  Eigen::Vector3f base = Eigen::Vector3f::Zero();
  float radius = 0.25F;
  float height = 1.75F;
  std::uint32_t label = kPerson;
};

/// A patch of the ground height field over x in [x0, x1), y in [y0, y1):
/// z = z0 + slope * (x - x0). slope 0 with z0 > 0 makes raised ground (sidewalk behind a
/// curb). Wherever the ground height jumps across the patch border, a vertical step face
/// labelled `side_label` is rendered (curb side, retaining wall).
struct GroundPatch {
  float x0 = 0.0F, x1 = 1.0F, y0 = 0.0F, y1 = 1.0F;
  float z0 = 0.0F;
  float slope = 0.0F;  ///< dz/dx (0.12 = 12 %)
  std::uint32_t label = kRoad;
  std::uint32_t side_label = kOtherStructure;

  bool contains(float x, float y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
  float heightAt(float x) const { return z0 + slope * (x - x0); }
};

/// Result of a ray cast.
struct Hit {
  float t = 0.0F;                                     ///< distance along the unit direction
  Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();  ///< unit, facing the ray origin
  std::uint32_t label = kUnlabeled;
  bool ground = false;  ///< hit the ground surface itself (floor or a patch, not a step face)
};

/// A static scene in the world frame (z up, floor at z = 0 unless patches raise it).
/// The ground is a height field: the flat floor everywhere except where a GroundPatch
/// defines it (the first patch containing (x, y) wins). Everything else is primitives.
/// Not thread-safe for writes; raycast() is const and may run concurrently.
class Scene {
 public:
  Scene();

  /// The flat floor outside patches; disabled = no floor there (rays fall through).
  void setFloor(bool enabled, float z = 0.0F, std::uint32_t label = kRoad);
  bool floorEnabled() const { return floor_enabled_; }
  float floorZ() const { return floor_z_; }
  std::uint32_t floorLabel() const { return floor_label_; }

  void add(const Plane& plane);
  void add(const Box& box);
  void add(const Cylinder& cylinder);
  void add(const GroundPatch& patch);

  const std::vector<Plane>& planes() const { return planes_; }
  const std::vector<Box>& boxes() const { return boxes_; }
  const std::vector<Cylinder>& cylinders() const { return cylinders_; }
  const std::vector<GroundPatch>& patches() const { return patches_; }

  /// True floor height at (x, y): the owning patch's height, else the floor z.
  float groundHeight(float x, float y) const;
  /// Index of the patch that owns (x, y), -1 for the flat floor.
  int patchAt(float x, float y) const;

  /// Nearest hit along origin + t * dir (dir unit) with t in (1e-4, max_t]. False: none.
  bool raycast(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float max_t, Hit& hit) const;

  /// The sorted list of SemanticKITTI labels any surface of the scene can return.
  std::vector<std::uint32_t> labels() const;

 private:
  struct Aabb {
    Eigen::Vector3f lo, hi;
  };
  struct Item {  // a bounded primitive in the BVH
    std::uint8_t kind;  // 0 plane, 1 box, 2 cylinder
    std::uint32_t index;
    Aabb box;
  };
  struct Node {
    Aabb box;
    std::int32_t left = -1, right = -1;  // children; -1 for a leaf
    std::uint32_t first = 0, count = 0;  // leaf range in items_
  };
  struct BoxCache {  // box in local frame for fast intersection
    float c, s;       // cos/sin of yaw
    Eigen::Vector3f half;
  };

  void rebuildBvh();
  std::int32_t buildNode(std::uint32_t first, std::uint32_t count);
  bool castGround(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float& best, Hit& hit) const;
  bool castItem(const Item& item, const Eigen::Vector3f& o, const Eigen::Vector3f& d, float& best,
                Hit& hit) const;

  bool floor_enabled_ = true;
  float floor_z_ = 0.0F;
  std::uint32_t floor_label_ = kRoad;
  std::vector<Plane> planes_;
  std::vector<Box> boxes_;
  std::vector<BoxCache> box_cache_;
  std::vector<Cylinder> cylinders_;
  std::vector<GroundPatch> patches_;
  std::vector<std::uint32_t> infinite_planes_;  // indices into planes_, tested on every ray
  std::vector<Item> items_;
  std::vector<Node> nodes_;
};

/// Names accepted by makeScene(): flat, hall, yard.
std::vector<std::string> sceneNames();

/// Builds a named scene; `seed` jitters object placement (same seed, same scene).
/// Throws std::invalid_argument listing the names for an unknown one.
///
/// "flat": the infinite floor z = 0 (40) and nothing else.
///
/// "hall": a factory hall x in [-30, 30], y in [-20, 20] m. Floor 40; walls 8 m high
///   around it and a ceiling (bounded plane) at z = 8 m, all 50. Six rack rows along x at
///   |y| = 5.5, 10.5, 15.5 (1.1 m deep, x in [-24.3, 24.3]), each 2.5-6 m high (seeded), built
///   from uprights every 2.7 m, shelf decks every 1.4 m and goods on some shelves, all 50.
///   A central aisle |y| < 4.9 holds 8 pallets 1.2 x 0.8 x 0.15 m (99), 4 people (cylinders
///   r 0.25, h 1.75; 30; one of them at x in [3.5, 8]) and a forklift (body 2.2 x 1.2 x 2.0 m,
///   mast and forks; 10) at x in [-12, -8]. No footprint is closer than 3 m to the origin or
///   1.2 m to the x axis, so the sensor can drive along x.
///
/// "yard": an outdoor asphalt area (floor 40). Ahead (y in [-6, 6]) the road is flat to
///   x = 10, rises 6 % to x = 18, 12 % to x = 34 (2.4 m high) and stays level to x = 60; its
///   side faces are retaining walls (52). Sidewalks 0.15 m high (tops 48, curb sides 52) at
///   y in [-8, -6] and [6, 8] for x in [-20, 10). A 20 % loading ramp (49) y in [10, 14],
///   x in [-15, -8) rising to 1.4 m, a dock platform (49) x in [-8, -3) behind it, and a
///   building wall (50) beyond y = 14. Low walls 1 m high (50) along y = -12 and x = -30.
///   A truck box 8 x 2.5 x 3.5 m (10) centred near (-10, -3.5) and a person (30) near (6, 2.5).
Scene makeScene(const std::string& name, std::uint32_t seed = 1);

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

/// Names accepted by sensorSpec(): hdl64 (alias kitti), os0-128, os1-128, os0-64, vlp16.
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
  std::vector<SimPoint> points;  ///< row-major, width * height
  Eigen::Isometry3f sensor_to_base = Eigen::Isometry3f::Identity();  ///< sensor -> base_link
  Eigen::Isometry3f base_to_world = Eigen::Isometry3f::Identity();   ///< as simulated
  hfsd::SensorModel model;  ///< the beam geometry used

  bool organized() const { return height > 1; }
};

/// sensor -> base_link of the mount options: T(mount) * Rz(yaw) * Ry(pitch) * Rx(roll).
Eigen::Isometry3f sensorToBase(const SimOptions& options);

/// Casts one ray per pixel: direction (cos t cos p, cos t sin p, sin t) with (p, t) from
/// SphericalProjection::pixelToAngles. Deterministic for options.seed.
/// Throws std::invalid_argument on bad options (dropout outside [0, 1], negative sigma...).
SimCloud simulate(const Scene& scene, const SensorSpec& sensor, const SimOptions& options = SimOptions());

// ------------------------------------------------------------------------------ packing

enum class PointLayout {
  Xyz12,        ///< x y z float32
  Kitti16,      ///< x y z intensity float32
  OusterPcd22,  ///< x y z intensity f32, ring u16 @16, range u32 @18 (22 bytes, unaligned)
  OusterRos48,  ///< ouster-ros: xyz @0 (+pad), intensity f32 @16, t u32 @20, reflectivity u16 @24,
                ///< ring u16 @26, ambient u16 @28, range u32 @32, padded to 48
  Float64Xyz,   ///< x y z float64 (24 bytes)
};

/// Name of a layout ("xyz12", "kitti16", "ouster_pcd22", "ouster_ros48", "float64_xyz").
const char* toString(PointLayout layout);
/// All layouts, for tests that loop over them.
std::vector<PointLayout> allPointLayouts();

/// A point buffer with the description a sensor_msgs/PointCloud2 would carry.
struct PackedCloud {
  /// sensor_msgs/PointField datatype codes.
  enum : std::uint8_t { INT8 = 1, UINT8 = 2, INT16 = 3, UINT16 = 4, INT32 = 5, UINT32 = 6, FLOAT32 = 7, FLOAT64 = 8 };
  struct Field {
    std::string name;
    std::uint32_t offset;
    std::uint8_t datatype;
    std::uint32_t count;
  };

  std::vector<std::uint8_t> bytes;
  std::vector<Field> fields;
  std::uint32_t width = 0, height = 0, point_step = 0, row_step = 0;

  /// The field with this name, nullptr when absent.
  const Field* field(const std::string& name) const;
  /// A view of `bytes` (valid while this object lives and is not modified).
  hfsd::CloudView view() const;
};

/// Packs a cloud. with_label_field appends a uint32 "label" at the end of each point
/// (point_step + 4). No-return points have x y z intensity range = 0 (ring and t kept).
PackedCloud pack(const SimCloud& cloud, PointLayout layout, bool with_label_field = false);

// ------------------------------------------------------------------------------ writers

/// float32 x y z intensity per point, in cloud order (organized no-returns included as
/// zeros, so the file stays aligned with writeLabels). Throws std::runtime_error on I/O.
void writeKittiBin(const std::string& path, const SimCloud& cloud);
/// uint32 label per point, in cloud order (SemanticKITTI .label, instance 0).
void writeLabels(const std::string& path, const SimCloud& cloud);

}  // namespace sim
}  // namespace hfsd
