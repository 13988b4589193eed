// Analytic scenes for labelled synthetic LiDAR: SemanticKITTI labels, bounded primitives
// (planes, boxes, cylinders, sloped ground patches) and a BVH ray caster over them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace hfsd {
namespace sim {

/// SemanticKITTI class ids used by the simulator.
enum SemanticLabel : std::uint32_t {
  kUnlabeled = 0,  ///< no return
  kOutlier = 1,    ///< mirrored below-floor returns (wet-floor reflections)
  kCar = 10,       ///< trucks, forklift bodies
  kPerson = 30,
  kRoad = 40,            ///< floor, asphalt
  kSidewalk = 48,        ///< curb tops
  kTerrain = 72,         ///< grass, soil (ground, not free space on the hfsd protocol)
  kOtherGround = 49,     ///< ramps, loading-dock platforms
  kBuilding = 50,        ///< walls, racks, ceiling, low walls
  kOtherStructure = 52,  ///< curb sides, retaining walls of raised ground
  kVegetation = 70,      ///< canopies, bushes, leaf litter (not scored by the benchmark protocol)
  kTrunk = 71,           ///< tree trunks, roots, low branches, fallen logs
  kOtherObject = 99,     ///< pallets, undergrowth
};

/// True for the free-space classes of the `hfsd` protocol {40, 44, 48, 49, 60}.
bool isGroundLabel(std::uint32_t label);

/// True for the ground of the benchmark protocol: those and terrain (72).
inline bool isBenchmarkGround(std::uint32_t label) { return isGroundLabel(label) || (label & 0xFFFFU) == kTerrain; }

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
/// labelled `side_label` is rendered (curb side, retaining wall). A patch labelled kUnlabeled
/// returns nothing (standing water: the beam reflects away): a ray whose nearest hit is its
/// surface gives no return.
struct GroundPatch {
  float x0 = 0.0F, x1 = 1.0F, y0 = 0.0F, y1 = 1.0F;
  float z0 = 0.0F;
  float slope = 0.0F;  ///< dz/dx (0.12 = 12 %)
  std::uint32_t label = kRoad;
  std::uint32_t side_label = kOtherStructure;
  /// m; > 0: the surface is rough (grass, soil): its height varies by up to +-roughness in a
  /// fixed pattern of bumps about 10 cm across (step faces and the height field ignore it)
  float roughness = 0.0F;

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

  /// The true drop edges: points every `spacing` m along the patch borders where the ground
  /// height falls by more than `min_depth` across the border, each on the border at the
  /// upper side's height (x, y, z), with the depth of the fall (the lower side's height is
  /// z - depth). A dock edge, a pit's rim, the top edge of each step of a stair going down.
  struct DropPoint {
    Eigen::Vector3f point;
    float depth;
    Eigen::Vector2f down;  ///< unit, horizontal, from the upper side to the lower
  };
  std::vector<DropPoint> dropEdges(float min_depth, float spacing = 0.05F) const;

  /// Nearest hit along origin + t * dir (dir unit) with t in (1e-4, max_t]. False: none.
  bool raycast(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float max_t, Hit& hit) const;

  /// The sorted list of SemanticKITTI labels any surface of the scene can return.
  std::vector<std::uint32_t> labels() const;

 private:
  struct Aabb {
    Eigen::Vector3f lo, hi;
  };
  struct Item {         // a bounded primitive in the BVH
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
    float c, s;      // cos/sin of yaw
    Eigen::Vector3f half;
  };

  void rebuildBvh();
  std::int32_t buildNode(std::uint32_t first, std::uint32_t count);
  bool castGround(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float& best, Hit& hit) const;
  bool castItem(const Item& item, const Eigen::Vector3f& o, const Eigen::Vector3f& d, float& best, Hit& hit) const;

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

}  // namespace sim
}  // namespace hfsd
