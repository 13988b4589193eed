#include "hfsd/obstacle_clusters.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace hfsd {

namespace {

// Neighbouring pixels are one object up to tolerance + kSpacingFactor x their beam spacing:
// a surface seen at 30 degrees incidence has points twice the perpendicular spacing apart.
constexpr float kSpacingFactor = 2.0F;

// Union-find over a forest where every parent index is <= its child's (the smaller root wins
// a union, path halving only moves towards smaller indices).
inline std::int32_t findRoot(std::int32_t* parent, std::int32_t i) {
  while (parent[i] != i) {  // path halving
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

inline void unite(std::int32_t* parent, std::int32_t a, std::int32_t b) {
  a = findRoot(parent, a);
  b = findRoot(parent, b);
  if (a == b) return;
  // The smaller index becomes the root: ids do not depend on the order of the joins, and a
  // root is the first pixel of its group in row-major order.
  if (a < b) {
    parent[b] = a;
  } else {
    parent[a] = b;
  }
}

}  // namespace

std::string checkClusterParams(const ClusterParams& p) {
  if (!(p.tolerance > 0.0F) || !std::isfinite(p.tolerance)) {
    return "cluster_tolerance " + std::to_string(p.tolerance) + " must be > 0";
  }
  if (p.min_points < 1) return "cluster_min_points " + std::to_string(p.min_points) + " must be >= 1";
  if (std::isnan(p.min_height) || std::isnan(p.max_height) || !(p.min_height < p.max_height)) {
    return "cluster height band [" + std::to_string(p.min_height) + ", " + std::to_string(p.max_height) +
           "] is empty";
  }
  if (p.max_points < p.min_points) {
    return "cluster_max_points " + std::to_string(p.max_points) + " must be >= cluster_min_points " +
           std::to_string(p.min_points);
  }
  return "";
}

ObstacleClusterer::ObstacleClusterer(const ClusterParams& params) { setParams(params); }

void ObstacleClusterer::setParams(const ClusterParams& params) {
  const std::string problem = checkClusterParams(params);
  if (!problem.empty()) throw InvalidInput(problem);
  params_ = params;
}

const ClusterResult& ObstacleClusterer::cluster(const Result& res, const Eigen::Isometry3f& T, bool wrap_columns) {
  const RangeImage& img = res.image;
  const int rows = img.rows(), cols = img.cols();
  const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  out_.clusters.clear();
  out_.groups = 0;
  out_.pixel_cluster.create(rows, cols, CV_32S);
  out_.pixel_cluster.setTo(-1);
  out_.point_cluster.assign(img.point_pixel.size(), -1);
  if (n == 0) return out_;
  if (res.labels.rows != rows || res.labels.cols != cols || res.z_target.rows != rows || res.z_target.cols != cols) {
    throw InvalidInput("result images do not match the range image");
  }

  // All images are continuous (created whole), so pixel i is row i / cols, column i % cols.
  const float* X = img.x.ptr<float>();
  const float* Y = img.y.ptr<float>();
  const float* Z = img.z.ptr<float>();
  const float* Rg = img.range.ptr<float>();
  const std::uint8_t* L = res.labels.ptr<std::uint8_t>();
  parent_.resize(n);
  std::int32_t* P = parent_.data();
  for (std::size_t i = 0; i < n; ++i) P[i] = L[i] == kObstacle ? static_cast<std::int32_t>(i) : -1;
  if (std::isfinite(params_.min_height) || std::isfinite(params_.max_height)) {
    // The band above the local ground: walk each column up from the bottom row, as the grid.
    const float* Zt = res.z_target.ptr<float>();
    col_ground_z_.assign(static_cast<std::size_t>(cols), res.ground_height);
    for (int r = rows - 1; r >= 0; --r) {
      const std::size_t row0 = static_cast<std::size_t>(r) * static_cast<std::size_t>(cols);
      for (int c = 0; c < cols; ++c) {
        const std::size_t i = row0 + static_cast<std::size_t>(c);
        float& ground = col_ground_z_[static_cast<std::size_t>(c)];
        if (L[i] == kGround) {
          ground = Zt[i];
        } else if (P[i] >= 0) {
          const float h = Zt[i] - ground;
          if (!(h >= params_.min_height && h <= params_.max_height)) P[i] = -1;
        }
      }
    }
  }

  const float tol = params_.tolerance;
  const auto close = [&](std::size_t a, std::size_t b) {
    const float dx = X[a] - X[b], dy = Y[a] - Y[b], dz = Z[a] - Z[b];
    const float d2 = dx * dx + dy * dy + dz * dz;
    if (d2 <= tol * tol) return true;
    // Beam spacing: the smaller range times the angle between the two rays (chord of the
    // unit directions, exact enough for neighbouring pixels).
    const float ra = Rg[a], rb = Rg[b];
    const float ux = X[a] / ra - X[b] / rb, uy = Y[a] / ra - Y[b] / rb, uz = Z[a] / ra - Z[b] / rb;
    const float thr = tol + kSpacingFactor * std::min(ra, rb) * std::sqrt(ux * ux + uy * uy + uz * uz);
    return d2 <= thr * thr;
  };

  // Right neighbour (the seam wraps) and the one below; across one pixel that is no obstacle
  // (a ground-labelled pixel on a pallet top, a dropout) to the next one, so an object is not
  // cut in two by a single pixel.
  const std::size_t stride = static_cast<std::size_t>(cols);
  for (int r = 0; r < rows; ++r) {
    const std::size_t row0 = static_cast<std::size_t>(r) * stride;
    for (int c = 0; c < cols; ++c) {
      const std::size_t i = row0 + static_cast<std::size_t>(c);
      if (parent_[i] < 0) continue;
      for (int step = 1; step <= 2; ++step) {
        int cj = c + step;
        if (cj >= cols) {
          if (!wrap_columns || cols <= step) break;
          cj -= cols;
        }
        const std::size_t j = row0 + static_cast<std::size_t>(cj);
        if (parent_[j] >= 0) {
          if (close(i, j)) unite(P, static_cast<std::int32_t>(i), static_cast<std::int32_t>(j));
          break;
        }
      }
      for (int step = 1; step <= 2 && r + step < rows; ++step) {
        const std::size_t j = i + static_cast<std::size_t>(step) * stride;
        if (parent_[j] >= 0) {
          if (close(i, j)) unite(P, static_cast<std::int32_t>(i), static_cast<std::int32_t>(j));
          break;
        }
      }
    }
  }

  // Flatten: parents precede children, so one forward pass leaves every pixel pointing at
  // its root; count the groups' sizes at the roots on the way.
  size_.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (P[i] < 0) continue;
    P[i] = P[P[i]];
    ++size_[static_cast<std::size_t>(P[i])];
  }
  // Ids for the groups within [min_points, max_points], in order of their first pixel.
  std::int32_t* pc = out_.pixel_cluster.ptr<std::int32_t>();
  std::int32_t* root_id = size_.data();  // reused: a root's size is read before its id is written
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<Eigen::Vector3d>& sums = sums_;
  sums.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (P[i] < 0) continue;
    const std::size_t root = static_cast<std::size_t>(P[i]);
    if (root == i) {  // the root comes first in row-major order
      ++out_.groups;
      const std::int32_t s = size_[i];
      root_id[i] = -1;
      if (s >= params_.min_points && s <= params_.max_points) {
        root_id[i] = static_cast<std::int32_t>(out_.clusters.size());
        ObstacleCluster cl;
        cl.id = static_cast<std::uint32_t>(out_.clusters.size());
        cl.min = Eigen::Vector3f::Constant(inf);
        cl.max = Eigen::Vector3f::Constant(-inf);
        out_.clusters.push_back(cl);
        sums.emplace_back(Eigen::Vector3d::Zero());
      }
    }
    const std::int32_t id = root_id[root];
    pc[i] = id;
    if (id < 0) continue;
    ObstacleCluster& cl = out_.clusters[static_cast<std::size_t>(id)];
    const Eigen::Vector3f p = T * Eigen::Vector3f(X[i], Y[i], Z[i]);
    cl.min = cl.min.cwiseMin(p);
    cl.max = cl.max.cwiseMax(p);
    sums[static_cast<std::size_t>(id)] += p.cast<double>();
    ++cl.pixels;
  }
  for (std::size_t k = 0; k < out_.clusters.size(); ++k) {
    ObstacleCluster& cl = out_.clusters[k];
    cl.centroid = (sums[k] / static_cast<double>(cl.pixels)).cast<float>();
  }

  const auto& pix = img.point_pixel;
  for (std::size_t i = 0; i < pix.size(); ++i) {
    if (pix[i] < 0) continue;
    const std::int32_t id = pc[pix[i]];
    out_.point_cluster[i] = id;
    if (id >= 0) ++out_.clusters[static_cast<std::size_t>(id)].points;
  }
  return out_;
}

}  // namespace hfsd
