// The named scenes (layouts documented at makeScene in the header).
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "sim/scenes.hpp"

namespace hfsd {
namespace sim {

namespace {

using Eigen::Vector3f;

class Rng {
 public:
  explicit Rng(std::uint32_t seed) : gen_(seed) {}
  float uniform(float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(gen_); }
  bool chance(float p) { return uniform(0.0F, 1.0F) < p; }
  float sign() { return chance(0.5F) ? 1.0F : -1.0F; }
  template <typename T>
  const T& pick(const std::vector<T>& v) {
    return v[std::uniform_int_distribution<std::size_t>(0, v.size() - 1)(gen_)];
  }

 private:
  std::mt19937 gen_;
};

// Rejection sampler for floor objects: keeps them apart and away from the origin.
class Placer {
 public:
  explicit Placer(float min_origin_dist) : r0_(min_origin_dist) {}

  // A free (x, y) with x in [x_lo, x_hi], |y| in [y_lo, y_hi], at least `clearance` (the
  // footprint radius) plus the other's clearance away from everything placed before.
  Eigen::Vector2f place(Rng& rng, float clearance, float x_lo, float x_hi, float y_lo, float y_hi) {
    Eigen::Vector2f p(x_hi, y_hi);
    for (int attempt = 0; attempt < 500; ++attempt) {
      p = Eigen::Vector2f(rng.uniform(x_lo, x_hi), rng.sign() * rng.uniform(y_lo, y_hi));
      if (p.norm() < r0_ + clearance) continue;
      bool free = true;
      for (const auto& q : placed_)
        if ((p - q.head<2>()).norm() < clearance + q.z()) free = false;
      if (free) break;
    }
    placed_.emplace_back(p.x(), p.y(), clearance);
    return p;
  }

 private:
  float r0_;
  std::vector<Vector3f> placed_;  // x, y, clearance
};

Box box(const Vector3f& centre, const Vector3f& size, std::uint32_t label, float yaw_deg = 0.0F) {
  Box b;
  b.centre = centre;
  b.size = size;
  b.label = label;
  b.yaw_deg = yaw_deg;
  return b;
}

// A box standing on z = base.
Box standing(float x, float y, float base, const Vector3f& size, std::uint32_t label, float yaw_deg = 0.0F) {
  return box(Vector3f(x, y, base + size.z() * 0.5F), size, label, yaw_deg);
}

Cylinder person(float x, float y, float base_z = 0.0F) {
  Cylinder c;
  c.base = Vector3f(x, y, base_z);
  c.radius = 0.25F;
  c.height = 1.75F;
  c.label = kPerson;
  return c;
}

GroundPatch patch(float x0, float x1, float y0, float y1, float z0, float slope, std::uint32_t label,
                  std::uint32_t side_label) {
  GroundPatch g;
  g.x0 = x0;
  g.x1 = x1;
  g.y0 = y0;
  g.y1 = y1;
  g.z0 = z0;
  g.slope = slope;
  g.label = label;
  g.side_label = side_label;
  return g;
}

// One rack row along x centred at y_c: uprights every bay, shelf decks, goods on some shelves.
void addRackRow(Scene& s, Rng& rng, float y_c, float x0, int bays, float height) {
  constexpr float kBay = 2.7F, kDepth = 1.1F, kPost = 0.1F, kDeck = 0.08F, kLevel = 1.4F;
  const float length = kBay * static_cast<float>(bays);
  for (int k = 0; k <= bays; ++k) {
    const float x = x0 + kBay * static_cast<float>(k);
    for (float side : {-1.0F, 1.0F})
      s.add(standing(x, y_c + side * (kDepth - kPost) * 0.5F, 0.0F, Vector3f(kPost, kPost, height), kBuilding));
  }
  // Deck tops: every kLevel while clear of the top, plus the top deck.
  std::vector<float> levels{0.0F};  // goods also stand on the floor
  for (float z = kLevel; z <= height - 0.5F; z += kLevel) levels.push_back(z);
  for (std::size_t l = 1; l < levels.size(); ++l)
    s.add(box(Vector3f(x0 + length * 0.5F, y_c, levels[l] - kDeck * 0.5F), Vector3f(length, kDepth, kDeck), kBuilding));
  s.add(box(Vector3f(x0 + length * 0.5F, y_c, height - kDeck * 0.5F), Vector3f(length, kDepth, kDeck), kBuilding));
  levels.push_back(height - kDeck);  // the ceiling of the last gap

  for (int k = 0; k < bays; ++k) {
    const float xm = x0 + kBay * (static_cast<float>(k) + 0.5F);
    for (std::size_t l = 0; l + 1 < levels.size(); ++l) {
      if (!rng.chance(0.5F)) continue;
      const float gap = levels[l + 1] - kDeck - levels[l];
      const float h = std::min(rng.uniform(0.5F, 1.1F), gap - 0.1F);
      if (h < 0.2F) continue;
      const float w = rng.uniform(1.0F, 2.3F);
      s.add(standing(xm, y_c, levels[l], Vector3f(w, 0.9F, h), kBuilding));
    }
  }
}

Scene makeFlat() { return Scene(); }

Scene makeHall(std::uint32_t seed) {
  Rng rng(seed);
  Scene s;
  constexpr float kHx = 30.0F, kHy = 20.0F, kH = 8.0F, kWall = 0.3F;
  s.add(standing(kHx + kWall * 0.5F, 0.0F, 0.0F, Vector3f(kWall, 2 * (kHy + kWall), kH), kBuilding));
  s.add(standing(-kHx - kWall * 0.5F, 0.0F, 0.0F, Vector3f(kWall, 2 * (kHy + kWall), kH), kBuilding));
  s.add(standing(0.0F, kHy + kWall * 0.5F, 0.0F, Vector3f(2 * (kHx + kWall), kWall, kH), kBuilding));
  s.add(standing(0.0F, -kHy - kWall * 0.5F, 0.0F, Vector3f(2 * (kHx + kWall), kWall, kH), kBuilding));

  Plane ceiling;
  ceiling.point = Vector3f(0.0F, 0.0F, kH);
  ceiling.normal = -Vector3f::UnitZ();
  ceiling.label = kBuilding;
  ceiling.bounded = true;
  ceiling.axis_u = Vector3f::UnitX();
  ceiling.half_u = kHx + kWall;
  ceiling.half_v = kHy + kWall;
  s.add(ceiling);

  const std::vector<float> heights{2.5F, 3.5F, 4.5F, 6.0F};
  for (float y : {-15.5F, -10.5F, -5.5F, 5.5F, 10.5F, 15.5F}) addRackRow(s, rng, y, -24.3F, 18, rng.pick(heights));

  // The aisle |y| < 4.95 between the inner rows; footprints stay 1.2 m off the x axis so the
  // sensor can drive along it.
  Placer aisle(3.0F);

  // Forklift behind the origin: body, mast and forks.
  const Eigen::Vector2f f = aisle.place(rng, 1.6F, -12.0F, -8.0F, 2.6F, 3.4F);
  const float fx = f.x(), fy = f.y();
  const float fyaw = rng.uniform(-20.0F, 20.0F);
  const float c = std::cos(fyaw * static_cast<float>(M_PI) / 180.0F);
  const float sn = std::sin(fyaw * static_cast<float>(M_PI) / 180.0F);
  s.add(standing(fx, fy, 0.0F, Vector3f(2.2F, 1.2F, 2.0F), kCar, fyaw));
  s.add(standing(fx + 1.2F * c, fy + 1.2F * sn, 0.0F, Vector3f(0.15F, 1.0F, 3.0F), kCar, fyaw));
  for (float side : {-0.3F, 0.3F})
    s.add(standing(fx + 1.85F * c - side * sn, fy + 1.85F * sn + side * c, 0.05F, Vector3f(1.1F, 0.12F, 0.05F), kCar,
                   fyaw));
  // One person ahead of the origin so every seed shows one, three more after the pallets.
  const Eigen::Vector2f p0 = aisle.place(rng, 0.4F, 3.5F, 8.0F, 1.5F, 3.0F);
  s.add(person(p0.x(), p0.y()));
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector2f p = aisle.place(rng, 0.75F, -25.0F, 25.0F, 1.9F, 4.2F);
    const float yaw = (rng.chance(0.5F) ? 0.0F : 90.0F) + rng.uniform(-8.0F, 8.0F);
    s.add(standing(p.x(), p.y(), 0.0F, Vector3f(1.2F, 0.8F, 0.15F), kOtherObject, yaw));
    if (rng.chance(0.5F))  // a load on the pallet: still "other object"
      s.add(standing(p.x(), p.y(), 0.15F, Vector3f(1.1F, 0.7F, rng.uniform(0.4F, 1.2F)), kOtherObject, yaw));
  }
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector2f p = aisle.place(rng, 0.4F, -25.0F, 25.0F, 1.5F, 4.4F);
    s.add(person(p.x(), p.y()));
  }
  return s;
}

Scene makeYard(std::uint32_t seed) {
  Rng rng(seed);
  Scene s;
  // The road ahead: flat, 6 %, 12 %, level; retaining walls along its sides.
  s.add(patch(10.0F, 18.0F, -6.0F, 6.0F, 0.0F, 0.06F, kRoad, kOtherStructure));
  s.add(patch(18.0F, 34.0F, -6.0F, 6.0F, 0.48F, 0.12F, kRoad, kOtherStructure));
  s.add(patch(34.0F, 60.0F, -6.0F, 6.0F, 2.4F, 0.0F, kRoad, kOtherStructure));
  // Sidewalks behind 0.15 m curbs.
  s.add(patch(-20.0F, 10.0F, -8.0F, -6.0F, 0.15F, 0.0F, kSidewalk, kOtherStructure));
  s.add(patch(-20.0F, 10.0F, 6.0F, 8.0F, 0.15F, 0.0F, kSidewalk, kOtherStructure));
  // Lawns beside the sidewalks (grass, +-3 cm bumps, brighter than the asphalt) up to the low
  // wall, and one level with the yard behind the vehicle.
  GroundPatch lawn = patch(-20.0F, 10.0F, -11.8F, -8.0F, 0.15F, 0.0F, kTerrain, kOtherStructure);
  lawn.roughness = 0.05F;
  s.add(lawn);
  lawn = patch(-28.0F, -16.0F, -6.0F, 6.0F, 0.0F, 0.0F, kTerrain, kOtherStructure);
  lawn.roughness = 0.05F;
  s.add(lawn);
  // 20 % loading ramp up to a dock platform in front of a building.
  s.add(patch(-15.0F, -8.0F, 10.0F, 14.0F, 0.0F, 0.20F, kOtherGround, kOtherStructure));
  s.add(patch(-8.0F, -3.0F, 10.0F, 14.0F, 1.4F, 0.0F, kOtherGround, kOtherStructure));
  s.add(standing(-10.0F, 17.0F, 0.0F, Vector3f(20.0F, 6.0F, 6.0F), kBuilding));
  // Low walls.
  s.add(standing(-10.0F, -12.0F, 0.0F, Vector3f(40.0F, 0.25F, 1.0F), kBuilding));
  s.add(standing(-30.0F, -1.0F, 0.0F, Vector3f(0.25F, 22.0F, 1.0F), kBuilding));
  // A parked truck and a person.
  s.add(standing(-10.0F + rng.uniform(-1.0F, 1.0F), -3.5F, 0.0F, Vector3f(8.0F, 2.5F, 3.5F), kCar,
                 rng.uniform(-5.0F, 5.0F)));
  s.add(person(6.0F + rng.uniform(-0.5F, 0.5F), 2.5F + rng.uniform(-0.3F, 0.3F)));
  return s;
}

// The hall with a pit and a stairwell going down in the aisle.
Scene makeHallPit(std::uint32_t seed) {
  Scene s = makeHall(seed);
  Rng rng(seed * 7919U + 17U);
  // Pit 2 m along x, 1 m across, 0.5 m deep, ahead on the sensor's path (the aisle's
  // footprints keep 1.2 m off the x axis).
  const float pit_x = rng.uniform(5.0F, 8.0F);
  s.add(patch(pit_x, pit_x + 2.0F, -0.5F, 0.5F, -0.5F, 0.0F, kRoad, kOtherStructure));
  // Stairwell behind: 1.2 m wide, its top edge 4.5-6 m behind the origin (beyond the blind
  // circle of an HDL-64 1.8 m up, 3.9 m), 10 steps of 0.18 m
  // rise and 0.28 m tread going down away from the origin, a landing 1.8 m down at the foot.
  const float top = -rng.uniform(4.5F, 6.0F);
  constexpr float kRise = 0.18F, kTread = 0.28F;
  constexpr int kSteps = 10;
  for (int k = 0; k < kSteps; ++k) {
    const float x1 = top - kTread * static_cast<float>(k);
    s.add(patch(x1 - kTread, x1, -0.6F, 0.6F, -kRise * static_cast<float>(k + 1), 0.0F, kOtherGround, kOtherStructure));
  }
  const float foot = top - kTread * static_cast<float>(kSteps);
  s.add(
      patch(foot - 1.5F, foot, -0.6F, 0.6F, -kRise * static_cast<float>(kSteps), 0.0F, kOtherGround, kOtherStructure));
  return s;
}

// A loading dock 1.2 m above a yard, the vehicle on it.
Scene makeDock(std::uint32_t seed) {
  Rng rng(seed);
  Scene s;
  constexpr float kDrop = 1.2F;
  s.setFloor(true, -kDrop, kRoad);  // the yard
  const float edge_x = rng.uniform(4.0F, 8.0F);
  const float side_y = rng.uniform(3.0F, 5.0F);
  // The dock: level with base_link's floor, its front edge ahead, one side edge to the right.
  s.add(patch(-30.0F, edge_x, -side_y, 30.0F, 0.0F, 0.0F, kOtherGround, kOtherStructure));
  // A dock leveller ramp from the front edge down to the yard at 10 %, between side walls
  // (0.2 m thick, reaching 0.5 m above the dock).
  constexpr float kRampY0 = 2.0F, kRampY1 = 5.5F, kSlope = 0.10F;
  const float ramp_len = kDrop / kSlope;
  s.add(patch(edge_x, edge_x + ramp_len, kRampY0, kRampY1, 0.0F, -kSlope, kOtherGround, kOtherStructure));
  for (float y : {kRampY0 - 0.1F, kRampY1 + 0.1F})
    s.add(box(Vector3f(edge_x + 0.5F * ramp_len, y, 0.5F * (0.5F - kDrop)), Vector3f(ramp_len, 0.2F, 0.5F + kDrop),
              kBuilding));
  // The building behind the dock: its wall stands on the dock, across its whole width.
  s.add(standing(-12.0F, 0.5F * (20.0F - side_y), 0.0F, Vector3f(0.3F, 20.0F + side_y, 6.0F), kBuilding));
  // A person in the yard.
  s.add(person(edge_x + rng.uniform(6.0F, 10.0F), -side_y - rng.uniform(1.0F, 4.0F), -kDrop));
  return s;
}

// An off-road trail: a dirt track through rough grass over a level stretch, a 20 deg rise
// and a plateau, a 24 deg grass bank behind, a ditch, trees with roots, branches, undergrowth
// and leaf litter, bushes, a fallen log, a puddle and a person.
Scene makeTrail(std::uint32_t seed) {
  Rng rng(seed);
  Scene s;
  s.setFloor(true, 0.0F, kTerrain);
  constexpr float kHalfTrack = 1.5F, kWide = 60.0F;
  constexpr float kRiseX0 = 12.0F, kRiseX1 = 20.0F, kRise = 0.36F;    // 19.8 deg
  constexpr float kBankX0 = -24.0F, kBankX1 = -14.0F, kBank = 0.45F;  // 24.2 deg, up behind
  constexpr float kTop = kRise * (kRiseX1 - kRiseX0);                 // 2.88 m
  constexpr float kBankTop = kBank * (kBankX1 - kBankX0);             // 4.5 m
  constexpr float kGrass = 0.05F, kDirt = 0.015F;
  auto rough = [](GroundPatch g, float r) {
    g.roughness = r;
    return g;
  };
  // Patches in priority order (the first containing a point owns it).
  // A puddle on the track: no return.
  const float puddle_x = rng.uniform(5.5F, 6.5F);
  s.add(patch(puddle_x, puddle_x + rng.uniform(1.2F, 1.8F), -1.0F, rng.uniform(0.3F, 0.8F), 0.0F, 0.0F, kUnlabeled,
              kOtherStructure));
  // A ditch 1 m wide and 0.4 m deep right of the track on the level stretch; its walls are
  // the soil it is dug in: terrain, as its floor.
  s.add(rough(patch(-8.0F, 10.0F, -kHalfTrack - 1.0F, -kHalfTrack, -0.4F, 0.0F, kTerrain, kTerrain), 0.03F));
  // The dirt track: level, the rise, the plateau.
  s.add(rough(patch(kBankX1, kRiseX0, -kHalfTrack, kHalfTrack, 0.0F, 0.0F, kOtherGround, kOtherStructure), kDirt));
  s.add(rough(patch(kRiseX0, kRiseX1, -kHalfTrack, kHalfTrack, 0.0F, kRise, kOtherGround, kOtherStructure), kDirt));
  s.add(rough(patch(kRiseX1, 100.0F, -kHalfTrack, kHalfTrack, kTop, 0.0F, kOtherGround, kOtherStructure), kDirt));
  // Grass on the same profile, and the bank behind the track's end up to a level field.
  s.add(rough(patch(kBankX1, kRiseX0, -kWide, kWide, 0.0F, 0.0F, kTerrain, kOtherStructure), kGrass));
  s.add(rough(patch(kRiseX0, kRiseX1, -kWide, kWide, 0.0F, kRise, kTerrain, kOtherStructure), kGrass));
  s.add(rough(patch(kRiseX1, 100.0F, -kWide, kWide, kTop, 0.0F, kTerrain, kOtherStructure), kGrass));
  s.add(rough(patch(kBankX0, kBankX1, -kWide, kWide, kBankTop, -kBank, kTerrain, kOtherStructure), kGrass));
  s.add(rough(patch(-60.0F, kBankX0, -kWide, kWide, kBankTop, 0.0F, kTerrain, kOtherStructure), kGrass));

  Placer placer(3.5F);
  // A fallen log in the grass beside the level stretch.
  const Eigen::Vector2f lg = placer.place(rng, 2.5F, 4.0F, 9.0F, 4.0F, 6.0F);
  s.add(standing(lg.x(), lg.y(), -0.05F, Vector3f(rng.uniform(3.0F, 4.5F), 0.45F, 0.45F), kTrunk,
                 rng.uniform(-20.0F, 20.0F)));
  // A person on the track ahead, beyond the puddle.
  s.add(person(rng.uniform(8.5F, 10.5F), rng.uniform(-0.5F, 0.5F)));

  // Trees on the level ground either side (clear of the track and the ditch).
  for (int i = 0; i < 16; ++i) {
    const bool far = i >= 11;
    const Eigen::Vector2f p = far ? placer.place(rng, 1.5F, kRiseX1 + 1.0F, 40.0F, 3.0F, 14.0F)
                                  : placer.place(rng, 1.5F, -12.0F, kRiseX0 - 1.0F, 3.0F, 14.0F);
    const float g = s.groundHeight(p.x(), p.y());
    const float r = rng.uniform(0.12F, 0.35F);
    Cylinder trunk;
    trunk.base = Vector3f(p.x(), p.y(), g - 0.3F);
    trunk.radius = r;
    trunk.height = 0.3F + rng.uniform(6.0F, 12.0F);
    trunk.label = kTrunk;
    s.add(trunk);
    Cylinder crown;  // the canopy
    crown.radius = rng.uniform(1.5F, 3.0F);
    crown.base = Vector3f(p.x(), p.y(), g + std::min(rng.uniform(3.5F, 5.0F), trunk.height - 1.0F));
    crown.height = rng.uniform(2.0F, 4.0F);
    crown.label = kVegetation;
    s.add(crown);
    const float deg = static_cast<float>(M_PI) / 180.0F;
    // Roots: low ridges radiating from the foot, 8-15 cm high.
    const int roots = 3 + (rng.chance(0.5F) ? 1 : 0);
    const float a0 = rng.uniform(0.0F, 360.0F);
    for (int k = 0; k < roots; ++k) {
      const float a = a0 + 360.0F * static_cast<float>(k) / static_cast<float>(roots) + rng.uniform(-20.0F, 20.0F);
      const float len = rng.uniform(0.4F, 0.8F);
      const float d = r + 0.5F * len - 0.05F;
      s.add(standing(p.x() + d * std::cos(a * deg), p.y() + d * std::sin(a * deg), g - 0.02F,
                     Vector3f(len, 0.12F, rng.uniform(0.10F, 0.17F)), kTrunk, a));
    }
    // Low branches, 1.2-2.5 m up.
    const int branches = 1 + (rng.chance(0.5F) ? 1 : 0);
    for (int k = 0; k < branches; ++k) {
      const float a = rng.uniform(0.0F, 360.0F);
      const float len = rng.uniform(0.8F, 1.8F);
      const float d = r + 0.5F * len;
      s.add(box(Vector3f(p.x() + d * std::cos(a * deg), p.y() + d * std::sin(a * deg), g + rng.uniform(1.2F, 2.5F)),
                Vector3f(len, 0.08F, 0.08F), kTrunk, a));
    }
    // Undergrowth at the foot, 0.1-0.45 m above the grass (obstacles: other object).
    const int shrubs = 1 + static_cast<int>(rng.uniform(0.0F, 2.99F));
    for (int k = 0; k < shrubs; ++k) {
      const float a = rng.uniform(0.0F, 360.0F) * deg;
      const float d = r + rng.uniform(0.3F, 1.0F);
      Cylinder shrub;
      shrub.base = Vector3f(p.x() + d * std::cos(a), p.y() + d * std::sin(a), g - 0.05F);
      shrub.radius = rng.uniform(0.15F, 0.35F);
      shrub.height = rng.uniform(0.15F, 0.5F);
      shrub.label = kOtherObject;
      s.add(shrub);
    }
    // Leaf litter: a thin mat about the foot (vegetation, 3 cm above the grass's mean).
    s.add(standing(p.x(), p.y(), g - 0.01F, Vector3f(rng.uniform(1.0F, 1.6F), rng.uniform(1.0F, 1.6F), 0.04F),
                   kVegetation, rng.uniform(0.0F, 90.0F)));
  }
  // Bushes in the grass.
  for (int i = 0; i < 6; ++i) {
    const Eigen::Vector2f p = placer.place(rng, 1.3F, -12.0F, kRiseX0 - 1.0F, 3.0F, 14.0F);
    Cylinder bush;
    bush.base = Vector3f(p.x(), p.y(), s.groundHeight(p.x(), p.y()) - 0.05F);
    bush.radius = rng.uniform(0.5F, 1.2F);
    bush.height = rng.uniform(0.6F, 1.5F);
    bush.label = kVegetation;
    s.add(bush);
  }
  return s;
}
}  // namespace

std::vector<std::string> sceneNames() { return {"flat", "hall", "yard", "dock", "hall_pit", "trail"}; }

Scene makeScene(const std::string& name, std::uint32_t seed) {
  if (name == "flat") return makeFlat();
  if (name == "hall") return makeHall(seed);
  if (name == "yard") return makeYard(seed);
  if (name == "dock") return makeDock(seed);
  if (name == "hall_pit") return makeHallPit(seed);
  if (name == "trail") return makeTrail(seed);
  std::string known;
  for (const auto& n : sceneNames()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown scene '" + name + "' (known: " + known + ")");
}

}  // namespace sim
}  // namespace hfsd
