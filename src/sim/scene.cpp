// Scene geometry: height-field ground, analytic primitives and a small BVH over the bounded
// ones, so a 128 x 2048 scan of a few hundred primitives casts in a fraction of a second.
#include <algorithm>
#include <cmath>
#include <limits>

#include "sim/scene.hpp"

namespace hfsd {
namespace sim {

namespace {

// A fixed pattern of bumps in [-1, 1]: value noise on a 5 cm lattice (a hash of the lattice
// point), bilinearly interpolated, so neighbouring returns see related heights.
float latticeValue(std::int32_t i, std::int32_t j) {
  std::uint32_t h = static_cast<std::uint32_t>(i) * 0x8DA6B343U ^ static_cast<std::uint32_t>(j) * 0xD8163841U;
  h ^= h >> 13;
  h *= 0x5BD1E995U;
  h ^= h >> 15;
  return static_cast<float>(h & 0xFFFFU) / 32767.5F - 1.0F;
}

float bumps(float x, float y) {
  constexpr float kCell = 0.05F;
  const float u = x / kCell, v = y / kCell;
  const float fu = std::floor(u), fv = std::floor(v);
  const std::int32_t i = static_cast<std::int32_t>(fu), j = static_cast<std::int32_t>(fv);
  const float a = u - fu, b = v - fv;
  return (1.0F - a) * ((1.0F - b) * latticeValue(i, j) + b * latticeValue(i, j + 1)) +
         a * ((1.0F - b) * latticeValue(i + 1, j) + b * latticeValue(i + 1, j + 1));
}

constexpr float kEps = 1e-4F;       // minimum hit distance (no self-hits at t = 0)
constexpr float kParallel = 1e-9F;  // |denominator| below this: ray parallel to a surface
constexpr float kStepEps = 1e-3F;   // probe distance across a patch border
constexpr float kMinStep = 1e-4F;   // smaller height jumps render no step face

float inf() { return std::numeric_limits<float>::infinity(); }

// Reciprocal that stays finite in sign for axis-parallel rays.
Eigen::Vector3f safeInverse(const Eigen::Vector3f& d) {
  Eigen::Vector3f inv;
  for (int a = 0; a < 3; ++a) {
    const float v = std::fabs(d[a]) < 1e-20F ? std::copysign(1e-20F, d[a]) : d[a];
    inv[a] = 1.0F / v;
  }
  return inv;
}

// Ray vs. axis-aligned box; true when [0, tmax] overlaps the box.
bool slab(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, const Eigen::Vector3f& o, const Eigen::Vector3f& inv,
          float tmax) {
  float t0 = 0.0F;
  float t1 = tmax;
  for (int a = 0; a < 3; ++a) {
    float ta = (lo[a] - o[a]) * inv[a];
    float tb = (hi[a] - o[a]) * inv[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = ta > t0 ? ta : t0;
    t1 = tb < t1 ? tb : t1;
    if (t0 > t1) return false;
  }
  return true;
}

Eigen::Vector3f facing(const Eigen::Vector3f& n, const Eigen::Vector3f& d) { return n.dot(d) > 0.0F ? -n : n; }

// Standing water (a patch labelled kUnlabeled) sends the beam away: no return.
bool absorbed(const Hit& hit) { return hit.ground && hit.label == kUnlabeled; }

void setHit(Hit& hit, float t, const Eigen::Vector3f& n, const Eigen::Vector3f& d, std::uint32_t label, bool ground) {
  hit.t = t;
  hit.normal = facing(n, d);
  hit.label = label;
  hit.ground = ground;
}

}  // namespace

bool isGroundLabel(std::uint32_t label) {
  const std::uint32_t c = label & 0xFFFFU;
  return c == 40 || c == 44 || c == 48 || c == 49 || c == 60;
}

Scene::Scene() = default;

void Scene::setFloor(bool enabled, float z, std::uint32_t label) {
  floor_enabled_ = enabled;
  floor_z_ = z;
  floor_label_ = label;
}

void Scene::add(const Plane& plane) {
  Plane p = plane;
  if (p.normal.norm() < 1e-6F) throw std::invalid_argument("Plane: normal must not be zero");
  p.normal.normalize();
  if (p.bounded) {
    // Gram-Schmidt so the rectangle is well defined whatever axis_u the caller gave.
    p.axis_u -= p.normal * p.normal.dot(p.axis_u);
    if (p.axis_u.norm() < 1e-6F) throw std::invalid_argument("Plane: axis_u must not be parallel to the normal");
    p.axis_u.normalize();
    if (!(p.half_u > 0.0F) || !(p.half_v > 0.0F)) throw std::invalid_argument("Plane: bounds must be positive");
  }
  planes_.push_back(p);
  if (!p.bounded)
    infinite_planes_.push_back(static_cast<std::uint32_t>(planes_.size() - 1));
  else
    rebuildBvh();
}

void Scene::add(const Box& box) {
  if (!(box.size.minCoeff() > 0.0F)) throw std::invalid_argument("Box: size must be positive");
  boxes_.push_back(box);
  const float yaw = box.yaw_deg * static_cast<float>(M_PI) / 180.0F;
  box_cache_.push_back(BoxCache{std::cos(yaw), std::sin(yaw), box.size * 0.5F});
  rebuildBvh();
}

void Scene::add(const Cylinder& cylinder) {
  if (!(cylinder.radius > 0.0F) || !(cylinder.height > 0.0F))
    throw std::invalid_argument("Cylinder: radius and height must be positive");
  cylinders_.push_back(cylinder);
  rebuildBvh();
}

void Scene::add(const GroundPatch& patch) {
  if (!(patch.x1 > patch.x0) || !(patch.y1 > patch.y0))
    throw std::invalid_argument("GroundPatch: need x1 > x0 and y1 > y0");
  patches_.push_back(patch);
}

int Scene::patchAt(float x, float y) const {
  for (std::size_t i = 0; i < patches_.size(); ++i)
    if (patches_[i].contains(x, y)) return static_cast<int>(i);
  return -1;
}

float Scene::groundHeight(float x, float y) const {
  const int i = patchAt(x, y);
  return i < 0 ? floor_z_ : patches_[static_cast<std::size_t>(i)].heightAt(x);
}

std::vector<Scene::DropPoint> Scene::dropEdges(float min_depth, float spacing) const {
  std::vector<DropPoint> out;
  if (!(spacing > 0.0F)) return out;
  for (const GroundPatch& g : patches_) {
    for (int side = 0; side < 4; ++side) {
      const bool along_y = side < 2;  // border x = const, running along y
      const float fixed = side == 0 ? g.x0 : side == 1 ? g.x1 : side == 2 ? g.y0 : g.y1;
      const float outward = (side == 0 || side == 2) ? -1.0F : 1.0F;
      const float a0 = along_y ? g.y0 : g.x0, a1 = along_y ? g.y1 : g.x1;
      for (float a = a0 + 0.5F * spacing; a < a1; a += spacing) {
        Eigen::Vector2f on = along_y ? Eigen::Vector2f(fixed, a) : Eigen::Vector2f(a, fixed);
        Eigen::Vector2f n = along_y ? Eigen::Vector2f(outward, 0.0F) : Eigen::Vector2f(0.0F, outward);
        const Eigen::Vector2f in = on - kStepEps * n, out_p = on + kStepEps * n;
        const float h_in = groundHeight(in.x(), in.y()), h_out = groundHeight(out_p.x(), out_p.y());
        // Each border is seen from both of its patches (or from one and the floor): report it
        // from the upper side only, so a border between two patches is listed once.
        if (h_in - h_out > min_depth) {
          out.push_back(DropPoint{Eigen::Vector3f(on.x(), on.y(), h_in), h_in - h_out, n});
        } else if (h_out - h_in > min_depth && patchAt(out_p.x(), out_p.y()) < 0) {
          out.push_back(DropPoint{Eigen::Vector3f(on.x(), on.y(), h_out), h_out - h_in, -n});
        }
      }
    }
  }
  return out;
}

std::vector<std::uint32_t> Scene::labels() const {
  std::vector<std::uint32_t> out;
  if (floor_enabled_) out.push_back(floor_label_);
  for (const auto& p : patches_) {
    out.push_back(p.label);
    out.push_back(p.side_label);
  }
  for (const auto& p : planes_) out.push_back(p.label);
  for (const auto& b : boxes_) out.push_back(b.label);
  for (const auto& c : cylinders_) out.push_back(c.label);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

// ------------------------------------------------------------------------------ BVH

void Scene::rebuildBvh() {
  items_.clear();
  nodes_.clear();
  for (std::size_t i = 0; i < planes_.size(); ++i) {
    const Plane& p = planes_[i];
    if (!p.bounded) continue;
    const Eigen::Vector3f v = p.normal.cross(p.axis_u);
    Aabb b{p.point, p.point};
    for (float su : {-1.0F, 1.0F})
      for (float sv : {-1.0F, 1.0F}) {
        const Eigen::Vector3f c = p.point + su * p.half_u * p.axis_u + sv * p.half_v * v;
        b.lo = b.lo.cwiseMin(c);
        b.hi = b.hi.cwiseMax(c);
      }
    b.lo.array() -= 1e-3F;  // a flat box has zero thickness: keep the slab test robust
    b.hi.array() += 1e-3F;
    items_.push_back(Item{0, static_cast<std::uint32_t>(i), b});
  }
  for (std::size_t i = 0; i < boxes_.size(); ++i) {
    const BoxCache& k = box_cache_[i];
    const float ex = std::fabs(k.c) * k.half.x() + std::fabs(k.s) * k.half.y();
    const float ey = std::fabs(k.s) * k.half.x() + std::fabs(k.c) * k.half.y();
    const Eigen::Vector3f e(ex, ey, k.half.z());
    items_.push_back(Item{1, static_cast<std::uint32_t>(i), Aabb{boxes_[i].centre - e, boxes_[i].centre + e}});
  }
  for (std::size_t i = 0; i < cylinders_.size(); ++i) {
    const Cylinder& c = cylinders_[i];
    const Eigen::Vector3f lo(c.base.x() - c.radius, c.base.y() - c.radius, c.base.z());
    const Eigen::Vector3f hi(c.base.x() + c.radius, c.base.y() + c.radius, c.base.z() + c.height);
    items_.push_back(Item{2, static_cast<std::uint32_t>(i), Aabb{lo, hi}});
  }
  if (!items_.empty()) {
    nodes_.reserve(2 * items_.size());
    buildNode(0, static_cast<std::uint32_t>(items_.size()));
  }
}

std::int32_t Scene::buildNode(std::uint32_t first, std::uint32_t count) {
  const auto id = static_cast<std::int32_t>(nodes_.size());
  nodes_.emplace_back();
  Aabb box = items_[first].box;
  Eigen::Vector3f cmin = (box.lo + box.hi) * 0.5F;
  Eigen::Vector3f cmax = cmin;
  for (std::uint32_t i = first; i < first + count; ++i) {
    box.lo = box.lo.cwiseMin(items_[i].box.lo);
    box.hi = box.hi.cwiseMax(items_[i].box.hi);
    const Eigen::Vector3f c = (items_[i].box.lo + items_[i].box.hi) * 0.5F;
    cmin = cmin.cwiseMin(c);
    cmax = cmax.cwiseMax(c);
  }
  nodes_[static_cast<std::size_t>(id)].box = box;
  if (count <= 4) {
    nodes_[static_cast<std::size_t>(id)].first = first;
    nodes_[static_cast<std::size_t>(id)].count = count;
    return id;
  }
  // Median split along the widest spread of centroids.
  int axis = 0;
  (cmax - cmin).maxCoeff(&axis);
  const std::uint32_t half = count / 2;
  std::nth_element(items_.begin() + first, items_.begin() + first + half, items_.begin() + first + count,
                   [axis](const Item& a, const Item& b) {
                     return a.box.lo[axis] + a.box.hi[axis] < b.box.lo[axis] + b.box.hi[axis];
                   });
  const std::int32_t left = buildNode(first, half);
  const std::int32_t right = buildNode(first + half, count - half);
  nodes_[static_cast<std::size_t>(id)].left = left;
  nodes_[static_cast<std::size_t>(id)].right = right;
  return id;
}

// ------------------------------------------------------------------------------ ray casting

bool Scene::castGround(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float& best, Hit& hit) const {
  bool found = false;
  if (floor_enabled_ && std::fabs(d.z()) > kParallel) {
    const float t = (floor_z_ - o.z()) / d.z();
    if (t > kEps && t < best) {
      const Eigen::Vector3f p = o + t * d;
      if (patchAt(p.x(), p.y()) < 0) {
        best = t;
        setHit(hit, t, Eigen::Vector3f::UnitZ(), d, floor_label_, true);
        found = true;
      }
    }
  }
  if (patches_.empty()) return found;

  // All patches share one z range for their quick reject: a step face may reach down to
  // the floor or up to a neighbouring patch, so per-patch heights alone are not enough.
  float zlo = floor_z_, zhi = floor_z_;
  for (const auto& p : patches_) {
    zlo = std::min({zlo, p.heightAt(p.x0), p.heightAt(p.x1)});
    zhi = std::max({zhi, p.heightAt(p.x0), p.heightAt(p.x1)});
  }
  const Eigen::Vector3f inv = safeInverse(d);

  for (std::size_t i = 0; i < patches_.size(); ++i) {
    const GroundPatch& g = patches_[i];
    if (!slab(Eigen::Vector3f(g.x0, g.y0, zlo - kStepEps), Eigen::Vector3f(g.x1, g.y1, zhi + kStepEps), o, inv, best))
      continue;
    // The patch surface z = z0 + slope (x - x0).
    const float denom = d.z() - g.slope * d.x();
    if (std::fabs(denom) > kParallel) {
      const float t = (g.z0 + g.slope * (o.x() - g.x0) - o.z()) / denom;
      if (t > kEps && t < best) {
        const Eigen::Vector3f p = o + t * d;
        if (patchAt(p.x(), p.y()) == static_cast<int>(i)) {
          // A rough patch: the surface moved by its bumps' height, along the ray.
          const float dt =
              g.roughness > 0.0F ? std::clamp(g.roughness * bumps(p.x(), p.y()) / denom, -0.5F, 0.5F) : 0.0F;
          if (t + dt > kEps && t + dt < best) {
            best = t + dt;
            setHit(hit, best, Eigen::Vector3f(-g.slope, 0.0F, 1.0F).normalized(), d, g.label, true);
            found = true;
          }
        }
      }
    }
    // Vertical step faces on the four borders where the height field jumps.
    for (int side = 0; side < 4; ++side) {
      const int axis = side < 2 ? 0 : 1;  // 0: face x = const, 1: face y = const
      const float plane = side == 0 ? g.x0 : side == 1 ? g.x1 : side == 2 ? g.y0 : g.y1;
      const float outward = (side == 0 || side == 2) ? -1.0F : 1.0F;
      if (std::fabs(d[axis]) <= kParallel) continue;
      const float t = (plane - o[axis]) / d[axis];
      if (!(t > kEps && t < best)) continue;
      const Eigen::Vector3f p = o + t * d;
      const int other = 1 - axis;
      const float lo = other == 0 ? g.x0 : g.y0;
      const float hi = other == 0 ? g.x1 : g.y1;
      if (p[other] < lo || p[other] > hi) continue;
      Eigen::Vector2f in(p.x(), p.y()), out(p.x(), p.y());
      in[axis] -= outward * kStepEps;
      out[axis] += outward * kStepEps;
      const float h_in = groundHeight(in.x(), in.y());
      const float h_out = groundHeight(out.x(), out.y());
      if (std::fabs(h_in - h_out) < kMinStep) continue;
      if (p.z() < std::min(h_in, h_out) || p.z() > std::max(h_in, h_out)) continue;
      Eigen::Vector3f n = Eigen::Vector3f::Zero();
      n[axis] = outward;
      best = t;
      setHit(hit, t, n, d, g.side_label, false);
      found = true;
    }
  }
  return found;
}

bool Scene::castItem(const Item& item, const Eigen::Vector3f& o, const Eigen::Vector3f& d, float& best,
                     Hit& hit) const {
  if (item.kind == 0) {
    const Plane& p = planes_[item.index];
    const float denom = p.normal.dot(d);
    if (std::fabs(denom) <= kParallel) return false;
    const float t = p.normal.dot(p.point - o) / denom;
    if (!(t > kEps && t < best)) return false;
    const Eigen::Vector3f r = o + t * d - p.point;
    if (std::fabs(r.dot(p.axis_u)) > p.half_u || std::fabs(r.dot(p.normal.cross(p.axis_u))) > p.half_v) return false;
    best = t;
    setHit(hit, t, p.normal, d, p.label, false);
    return true;
  }
  if (item.kind == 1) {
    const Box& b = boxes_[item.index];
    const BoxCache& k = box_cache_[item.index];
    // Into the box frame: rotate by -yaw about z.
    const Eigen::Vector3f w = o - b.centre;
    const Eigen::Vector3f lo(k.c * w.x() + k.s * w.y(), -k.s * w.x() + k.c * w.y(), w.z());
    const Eigen::Vector3f ld(k.c * d.x() + k.s * d.y(), -k.s * d.x() + k.c * d.y(), d.z());
    float t0 = -inf(), t1 = inf();
    int a0 = -1, a1 = -1;
    for (int a = 0; a < 3; ++a) {
      if (std::fabs(ld[a]) <= kParallel) {
        if (std::fabs(lo[a]) > k.half[a]) return false;
        continue;
      }
      float ta = (-k.half[a] - lo[a]) / ld[a];
      float tb = (k.half[a] - lo[a]) / ld[a];
      if (ta > tb) std::swap(ta, tb);
      if (ta > t0) {
        t0 = ta;
        a0 = a;
      }
      if (tb < t1) {
        t1 = tb;
        a1 = a;
      }
      if (t0 > t1) return false;
    }
    float t;
    int axis;
    if (t0 > kEps) {
      t = t0;
      axis = a0;
    } else if (t1 > kEps) {
      t = t1;
      axis = a1;
    }  // origin inside the box
    else
      return false;
    if (t >= best || axis < 0) return false;
    Eigen::Vector3f ln = Eigen::Vector3f::Zero();
    ln[axis] = ld[axis] > 0.0F ? -1.0F : 1.0F;  // faces the origin in both cases
    const Eigen::Vector3f n(k.c * ln.x() - k.s * ln.y(), k.s * ln.x() + k.c * ln.y(), ln.z());
    best = t;
    setHit(hit, t, n, d, b.label, false);
    return true;
  }
  const Cylinder& c = cylinders_[item.index];
  bool found = false;
  const float ox = o.x() - c.base.x();
  const float oy = o.y() - c.base.y();
  const float a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-12F) {
    const float bq = ox * d.x() + oy * d.y();
    const float cq = ox * ox + oy * oy - c.radius * c.radius;
    const float disc = bq * bq - a * cq;
    if (disc >= 0.0F) {
      const float sq = std::sqrt(disc);
      for (float t : {(-bq - sq) / a, (-bq + sq) / a}) {
        if (!(t > kEps && t < best)) continue;
        const float z = o.z() + t * d.z();
        if (z < c.base.z() || z > c.base.z() + c.height) continue;
        best = t;
        setHit(hit, t, Eigen::Vector3f((ox + t * d.x()) / c.radius, (oy + t * d.y()) / c.radius, 0.0F), d, c.label,
               false);
        found = true;
        break;
      }
    }
  }
  if (std::fabs(d.z()) > kParallel) {
    for (float zc : {c.base.z(), c.base.z() + c.height}) {
      const float t = (zc - o.z()) / d.z();
      if (!(t > kEps && t < best)) continue;
      const float px = ox + t * d.x();
      const float py = oy + t * d.y();
      if (px * px + py * py > c.radius * c.radius) continue;
      best = t;
      setHit(hit, t, Eigen::Vector3f::UnitZ(), d, c.label, false);
      found = true;
    }
  }
  return found;
}

bool Scene::raycast(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float max_t, Hit& hit) const {
  float best = max_t * (1.0F + 1e-6F);  // inclusive max_t
  bool found = castGround(origin, dir, best, hit);

  for (std::uint32_t idx : infinite_planes_) {
    const Plane& p = planes_[idx];
    const float denom = p.normal.dot(dir);
    if (std::fabs(denom) <= kParallel) continue;
    const float t = p.normal.dot(p.point - origin) / denom;
    if (!(t > kEps && t < best)) continue;
    best = t;
    setHit(hit, t, p.normal, dir, p.label, false);
    found = true;
  }

  if (nodes_.empty()) return found && !absorbed(hit);
  const Eigen::Vector3f inv = safeInverse(dir);
  std::int32_t stack[64];
  int sp = 0;
  stack[sp++] = 0;
  while (sp > 0) {
    const Node& node = nodes_[static_cast<std::size_t>(stack[--sp])];
    if (!slab(node.box.lo, node.box.hi, origin, inv, best)) continue;
    if (node.left < 0) {
      for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
        const Item& item = items_[i];
        if (!slab(item.box.lo, item.box.hi, origin, inv, best)) continue;
        found = castItem(item, origin, dir, best, hit) || found;
      }
      continue;
    }
    // Depth is about log2(items / 4): 64 entries hold far more primitives than any scene.
    if (sp + 2 > 64) continue;
    stack[sp++] = node.right;
    stack[sp++] = node.left;
  }
  return found && !absorbed(hit);
}

}  // namespace sim
}  // namespace hfsd
