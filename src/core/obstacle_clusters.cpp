#include "hfsd/obstacle_clusters.hpp"
#include "hfsd/param_table.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "simd.hpp"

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
  // The smaller label becomes the root: a root is the label its group's first pixel (row-major
  // order) got, so roots come in the order of the groups' first pixels.
  if (a < b) {
    parent[b] = a;
  } else {
    parent[a] = b;
  }
}

// Bits of ObstacleClusterer::links_: a pixel joins its left partner (kLeft; kLeft2: two
// columns away, across a pixel that is no member) or its upper one (kUp, kUp2 likewise).
constexpr std::int32_t kLeft = 1, kLeft2 = 2, kUp = 4, kUp2 = 8;

// Two pixels are one object: within tol, or within tol + kSpacingFactor x their beam spacing
// (the smaller range times the chord between their unit ray directions d = (x, y, z) / range).
inline bool closePixels(float xa, float ya, float za, float ra, float dxa, float dya, float dza, float xb, float yb,
                        float zb, float rb, float dxb, float dyb, float dzb, float tol) {
  const float dx = xa - xb, dy = ya - yb, dz = za - zb;
  const float d2 = dx * dx + dy * dy + dz * dz;
  const float ux = dxa - dxb, uy = dya - dyb, uz = dza - dzb;
  const float rmin = rb < ra ? rb : ra;  // std::min(ra, rb)
  const float thr = tol + kSpacingFactor * rmin * std::sqrt(ux * ux + uy * uy + uz * uz);
  return (d2 <= tol * tol) | (d2 <= thr * thr);
}

// Members of one row: obstacle pixels, within the height band above the column's last ground
// pixel when `band` (walking up the image: rows in reverse order).
HFSD_SIMD_CLONES void memberRow(int n, const std::uint8_t* __restrict lab, const float* __restrict zt,
                                float* __restrict ground, std::uint8_t* __restrict member, float lo, float hi,
                                bool band) {
  for (int c = 0; c < n; ++c) {
    const bool iso = lab[c] == kObstacle, isg = isGround(lab[c]);
    const float g = ground[c];
    const float h = zt[c] - g;
    const bool in = (h >= lo) & (h <= hi);
    member[c] = static_cast<std::uint8_t>(iso & (!band | in));
    ground[c] = isg ? zt[c] : g;
  }
}

// Unit ray directions of one row (NaN or infinite where the range is 0: never read).
HFSD_SIMD_CLONES void dirRow(int n, const float* __restrict X, const float* __restrict Y, const float* __restrict Z,
                             const float* __restrict R, float* __restrict dx, float* __restrict dy,
                             float* __restrict dz) {
  for (int c = 0; c < n; ++c) {
    dx[c] = X[c] / R[c];
    dy[c] = Y[c] / R[c];
    dz[c] = Z[c] / R[c];
  }
}

// One row's pixel -> pixel values (x, y, z, range, direction x, y, z).
struct RowData {
  const float *x, *y, *z, *r, *dx, *dy, *dz;
};

// Member flags of a row as 0/1 ints (so the link loops run on one lane width).
HFSD_SIMD_CLONES void widenRow(int n, const std::uint8_t* __restrict m, std::int32_t* __restrict out) {
  for (int c = 0; c < n; ++c) out[c] = m[c];
}

// The left links of columns [2, n) of a row: each member pixel's left partner (the first
// member of c - 1, c - 2), when close.
HFSD_SIMD_CLONES void leftRow(int n, const std::int32_t* __restrict m, const float* __restrict x,
                              const float* __restrict y, const float* __restrict z, const float* __restrict r,
                              const float* __restrict dx, const float* __restrict dy, const float* __restrict dz,
                              float tol, std::int32_t* __restrict links) {
  for (int c = 2; c < n; ++c) {
    const int l1 = m[c - 1], lany = l1 | m[c - 2];
    const float xa = x[c - 1], xb = x[c - 2], ya = y[c - 1], yb = y[c - 2], za = z[c - 1], zb = z[c - 2];
    const float ra = r[c - 1], rb = r[c - 2];
    const float dxa = dx[c - 1], dxb = dx[c - 2], dya = dy[c - 1], dyb = dy[c - 2], dza = dz[c - 1], dzb = dz[c - 2];
    const bool close = closePixels(x[c], y[c], z[c], r[c], dx[c], dy[c], dz[c], l1 ? xa : xb, l1 ? ya : yb,
                                   l1 ? za : zb, l1 ? ra : rb, l1 ? dxa : dxb, l1 ? dya : dyb, l1 ? dza : dzb, tol);
    const int left = m[c] & lany & (close ? 1 : 0);
    links[c] = left * (l1 ? kLeft : kLeft | kLeft2);
  }
}

// The upper links of a row's pixels to the row above, where that pixel is a member and close
// (the partner two rows up, across a pixel that is no member, is left to the scalar scan).
HFSD_SIMD_CLONES void upRow(int n, const std::int32_t* __restrict m, const std::int32_t* __restrict m1,
                            const float* __restrict x, const float* __restrict y, const float* __restrict z,
                            const float* __restrict r, const float* __restrict dx, const float* __restrict dy,
                            const float* __restrict dz, const float* __restrict x1, const float* __restrict y1,
                            const float* __restrict z1, const float* __restrict r1, const float* __restrict dx1,
                            const float* __restrict dy1, const float* __restrict dz1, float tol,
                            std::int32_t* __restrict links) {
  for (int c = 0; c < n; ++c) {
    const bool close = closePixels(x[c], y[c], z[c], r[c], dx[c], dy[c], dz[c], x1[c], y1[c], z1[c], r1[c], dx1[c],
                                   dy1[c], dz1[c], tol);
    links[c] |= (m[c] & m1[c] & (close ? 1 : 0)) * kUp;
  }
}

constexpr int kLinkChunk = 64;  // columns whose directions and links are skipped at once where none is a member

// Whether any of n member flags is set.
HFSD_SIMD_CLONES bool anyMember(int n, const std::uint8_t* __restrict m) {
  std::uint32_t any = 0;
  for (int c = 0; c < n; ++c) any |= m[c];
  return any != 0;
}

// The columns of a row's members, in order; returns how many.
HFSD_SIMD_CLONES int membersOf(int n, const std::uint8_t* __restrict m, std::int32_t* __restrict idx) {
  int k = 0;
  for (int c = 0; c < n; ++c) {
    idx[k] = c;
    k += m[c];
  }
  return k;
}

// Pixel ids from the labels (members only).
HFSD_SIMD_CLONES void pixelIds(std::size_t n, const std::uint8_t* __restrict member,
                               const std::int32_t* __restrict label_id, std::int32_t* __restrict pc) {
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t l = member[i] ? pc[i] : 0;  // (a non-member's label is stale)
    pc[i] = member[i] ? label_id[l] : -1;
  }
}

// Input points' ids from their pixels'.
HFSD_SIMD_CLONES void pointIds(std::size_t n, const std::int32_t* __restrict pix, const std::int32_t* __restrict pc,
                               std::int32_t* __restrict out) {
  for (std::size_t i = 0; i < n; ++i) {
    const std::int32_t p = pix[i];
    out[i] = p < 0 ? -1 : pc[p < 0 ? 0 : p];
  }
}

}  // namespace

std::string checkClusterParams(const ClusterParams& p) {
  // Each row's range is the parameter table's; here what one row's range cannot say.
  const std::string range = checkClusterRanges(p);
  if (!range.empty()) return range;
  if (std::isnan(p.min_height) || std::isnan(p.max_height) || !(p.min_height < p.max_height)) {
    return "cluster height band [" + std::to_string(p.min_height) + ", " + std::to_string(p.max_height) + "] is empty";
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
  StageTimer timer(stage_ms_);
  out_.clusters.clear();
  out_.groups = 0;
  out_.pixel_cluster.create(rows, cols, CV_32S);
  const bool mismatch = n > 0 && (res.labels.rows != rows || res.labels.cols != cols || res.z_target.rows != rows ||
                                  res.z_target.cols != cols);
  if (n == 0 || mismatch) {
    out_.pixel_cluster.setTo(-1);
    out_.point_cluster.assign(img.point_pixel.size(), -1);
    if (mismatch) throw InvalidInput("result images do not match the range image");
    return out_;
  }

  findMembers(res);
  timer.lap("members");
  const std::int32_t n_labels = labelMembers(res, wrap_columns);
  timer.lap("labels");
  clusterGeometry(res, T, n_labels);
  timer.lap("geometry");
  clusterPoints(res);
  timer.lap("points");
  return out_;
}

// cluster()'s stages, in order.
void ObstacleClusterer::findMembers(const Result& res) {
  const RangeImage& img = res.image;
  const int rows = img.rows(), cols = img.cols();
  const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  const std::uint8_t* L = res.labels.ptr<std::uint8_t>();
  const std::size_t nc = static_cast<std::size_t>(cols);
  // Members: obstacle pixels, within the band above the local ground when it is one (walk
  // each column up from the bottom row, as the grid). A row of zeros after them stands for
  // the rows above the first.
  member_.resize(n + nc);
  std::uint8_t* const member = member_.data();
  std::fill(member + n, member + n + nc, std::uint8_t{0});
  const bool band = std::isfinite(params_.min_height) || std::isfinite(params_.max_height);
  col_ground_z_.assign(nc, res.ground_height);
  for (int r = rows - 1; r >= 0; --r) {
    const std::size_t row0 = static_cast<std::size_t>(r) * nc;
    memberRow(cols, L + row0, res.z_target.ptr<float>(r), col_ground_z_.data(), member + row0, params_.min_height,
              params_.max_height, band);
  }
}

// Links and labels, one scan of the image; returns how many labels it made.
std::int32_t ObstacleClusterer::labelMembers(const Result& res, bool wrap_columns) {
  const RangeImage& img = res.image;
  const int rows = img.rows(), cols = img.cols();
  const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  // All images are continuous (created whole), so pixel i is row i / cols, column i % cols.
  const float* X = img.x.ptr<float>();
  const float* Y = img.y.ptr<float>();
  const float* Z = img.z.ptr<float>();
  const float* Rg = img.range.ptr<float>();
  const std::size_t nc = static_cast<std::size_t>(cols);
  const std::uint8_t* const member = member_.data();
  // Scan in image order. Links: the right neighbour (seam wrapping) and the one below of the
  // rule, seen from the other pixel: each member pixel's left partner (c - 1, or c - 2 when
  // c - 1 is no member) and upper one, when close. A pixel takes its left partner's label,
  // else its upper one's, else a new one; where both differ they are joined. The seam's links
  // (a left partner on the row's other end) are joined after the row.
  const float tol = params_.tolerance;
  dir_.resize(9 * nc);
  links_.resize(nc);
  index_.resize(nc);
  wide_.resize(4 * nc);
  std::fill(wide_.begin() + static_cast<std::ptrdiff_t>(3 * nc), wide_.end(), 0);
  parent_.resize(n);
  count_.resize(n);
  std::int32_t* const parent = parent_.data();
  std::int32_t* const count = count_.data();
  std::int32_t* const links = links_.data();
  std::int32_t* const lbl0 = out_.pixel_cluster.ptr<std::int32_t>();
  std::int32_t n_labels = 0;
  for (int r = 0; r < rows; ++r) {
    const std::size_t row0 = static_cast<std::size_t>(r) * nc;
    float* const d = dir_.data() + static_cast<std::size_t>(r % 3) * 3 * nc;
    const RowData cur{X + row0, Y + row0, Z + row0, Rg + row0, d, d + nc, d + 2 * nc};
    const auto rowData = [&](int k) {  // row r - k (k = 1, 2), or the current one's (unused)
      if (r - k < 0) return cur;
      const std::size_t o = static_cast<std::size_t>(r - k) * nc;
      const float* dk = dir_.data() + static_cast<std::size_t>((r - k) % 3) * 3 * nc;
      return RowData{X + o, Y + o, Z + o, Rg + o, dk, dk + nc, dk + 2 * nc};
    };
    const RowData a1 = rowData(1), a2 = rowData(2);
    const std::uint8_t* m = member + row0;
    std::int32_t* const w = wide_.data() + static_cast<std::size_t>(r % 3) * nc;
    widenRow(cols, m, w);
    const std::int32_t* w1 = r >= 1 ? wide_.data() + static_cast<std::size_t>((r + 2) % 3) * nc : wide_.data() + 3 * nc;
    const std::int32_t* w2 = r >= 2 ? wide_.data() + static_cast<std::size_t>((r + 1) % 3) * nc : wide_.data() + 3 * nc;
    links[0] = links[1 % cols] = 0;
    // Directions and links only in stretches of the row that hold a member: a link is read
    // only at a member, every link test is gated by the members it joins, and a direction is
    // read only where its own row has a member there (a stretch without one is left as the
    // last cloud or row left it: gated off wherever it is read).
    for (int o = 0; o < cols; o += kLinkChunk) {
      const int k = std::min(kLinkChunk, cols - o);
      if (!anyMember(k, m + o)) continue;
      dirRow(k, cur.x + o, cur.y + o, cur.z + o, cur.r + o, d + o, d + nc + o, d + 2 * nc + o);
      // leftRow labels columns [2, n) of what it is given: from column o on, two before it.
      const int b = o >= 2 ? o - 2 : 0;
      leftRow(o + k - b, w + b, cur.x + b, cur.y + b, cur.z + b, cur.r + b, cur.dx + b, cur.dy + b, cur.dz + b, tol,
              links + b);
      upRow(k, w + o, w1 + o, cur.x + o, cur.y + o, cur.z + o, cur.r + o, cur.dx + o, cur.dy + o, cur.dz + o, a1.x + o,
            a1.y + o, a1.z + o, a1.r + o, a1.dx + o, a1.dy + o, a1.dz + o, tol, links + o);
    }
    // Columns 0 and 1 by the rule itself (their left partner may lie across the seam).
    int seam[2] = {-1, -1};  // the partner across the seam of columns 0 and 1
    for (int c = 0; c < std::min(cols, 2); ++c) {
      std::int32_t k = 0;
      if (m[c]) {
        for (int step = 1; step <= 2; ++step) {
          int cj = c - step;
          if (cj < 0) {
            if (!wrap_columns || cols <= step) break;
            cj += cols;
          }
          if (m[cj]) {
            if (closePixels(cur.x[c], cur.y[c], cur.z[c], cur.r[c], cur.dx[c], cur.dy[c], cur.dz[c], cur.x[cj],
                            cur.y[cj], cur.z[cj], cur.r[cj], cur.dx[cj], cur.dy[cj], cur.dz[cj], tol)) {
              if (cj < c) {
                k |= kLeft | (step == 2 ? kLeft2 : 0);
              } else {
                seam[c] = cj;
              }
            }
            break;
          }
        }
      }
      links[c] |= k;
    }
    // Labels, member pixels only.
    std::int32_t* const lbl = lbl0 + row0;
    std::int32_t* const idx = index_.data();
    const int n_members = membersOf(cols, m, idx);
    std::int32_t joined_a = -1, joined_b = -1;  // the last pair joined (runs repeat it)
    // A left partner is always the row's previous member (c - 1, or c - 2 when c - 1 is none):
    // its label stays in a register, and so does the count of a run of one label.
    std::int32_t prev = -1, run_label = -1, run = 0;
    for (int j = 0; j < n_members; ++j) {
      const int c = idx[j];
      std::int32_t k = links[c];
      if (r >= 2 && !w1[c] && w2[c] &&
          closePixels(cur.x[c], cur.y[c], cur.z[c], cur.r[c], cur.dx[c], cur.dy[c], cur.dz[c], a2.x[c], a2.y[c],
                      a2.z[c], a2.r[c], a2.dx[c], a2.dy[c], a2.dz[c], tol)) {
        k |= kUp | kUp2;  // across a pixel that is no member to the one two rows up
      }
      std::int32_t l = (k & kLeft) ? prev : -1;
      if (k & kUp) {
        const std::int32_t u = lbl[c - ((k & kUp2) ? 2 : 1) * cols];
        if (l < 0) {
          l = u;
        } else if (u != l && !(u == joined_b && l == joined_a)) {
          unite(parent, l, u);
          joined_a = l;
          joined_b = u;
        }
      }
      if (l < 0) {
        l = n_labels++;
        parent[l] = l;
        count[l] = 0;
      }
      lbl[c] = l;
      prev = l;
      if (l != run_label) {
        if (run_label >= 0) count[run_label] += run;
        run_label = l;
        run = 0;
      }
      ++run;
    }
    if (run_label >= 0) count[run_label] += run;
    for (int c = 0; c < 2; ++c) {
      if (seam[c] >= 0) unite(parent, lbl[c], lbl[seam[c]]);
    }
  }
  return n_labels;
}

// Groups, ids, pixel ids and the clusters' boxes and centroids.
void ObstacleClusterer::clusterGeometry(const Result& res, const Eigen::Isometry3f& T, std::int32_t n_labels) {
  const RangeImage& img = res.image;
  const std::size_t n = static_cast<std::size_t>(img.rows()) * static_cast<std::size_t>(img.cols());
  const float* X = img.x.ptr<float>();
  const float* Y = img.y.ptr<float>();
  const float* Z = img.z.ptr<float>();
  const std::uint8_t* const member = member_.data();
  std::int32_t* const parent = parent_.data();
  std::int32_t* const count = count_.data();
  std::int32_t* const lbl0 = out_.pixel_cluster.ptr<std::int32_t>();
  // Flatten: parents precede children, so one forward pass leaves every label pointing at
  // its root; the groups' sizes at the roots.
  for (std::int32_t l = 0; l < n_labels; ++l) parent[l] = parent[parent[l]];
  for (std::int32_t l = 0; l < n_labels; ++l) {
    if (parent[l] != l) count[parent[l]] += count[l];
  }
  // Ids for the groups within [min_points, max_points], in order of their first pixel.
  label_id_.resize(static_cast<std::size_t>(std::max<std::int32_t>(n_labels, 1)));
  std::int32_t* const label_id = label_id_.data();
  const float inf = std::numeric_limits<float>::infinity();
  for (std::int32_t l = 0; l < n_labels; ++l) {
    if (parent[l] != l) {
      label_id[l] = label_id[parent[l]];
      continue;
    }
    ++out_.groups;
    label_id[l] = -1;
    if (count[l] >= params_.min_points && count[l] <= params_.max_points) {
      label_id[l] = static_cast<std::int32_t>(out_.clusters.size());
      ObstacleCluster cl;
      cl.id = static_cast<std::uint32_t>(out_.clusters.size());
      cl.min = Eigen::Vector3f::Constant(inf);
      cl.max = Eigen::Vector3f::Constant(-inf);
      out_.clusters.push_back(cl);
    }
  }
  std::vector<Eigen::Vector3d>& sums = sums_;
  sums.assign(out_.clusters.size(), Eigen::Vector3d::Zero());
  // Pixel ids, then the clusters' geometry, pixels in image order (a run of one cluster's
  // pixels in registers: the same additions in the same order).
  std::int32_t* const pc = lbl0;
  pixelIds(n, member, label_id, pc);
  for (std::size_t i = 0; i < n;) {
    const std::int32_t id = pc[i];
    if (id < 0) {
      ++i;
      continue;
    }
    ObstacleCluster& cl = out_.clusters[static_cast<std::size_t>(id)];
    Eigen::Vector3f mn = cl.min, mx = cl.max;
    Eigen::Vector3d sum = sums[static_cast<std::size_t>(id)];
    const std::size_t first = i;
    for (; i < n && pc[i] == id; ++i) {
      const Eigen::Vector3f p = T * Eigen::Vector3f(X[i], Y[i], Z[i]);
      mn = mn.cwiseMin(p);
      mx = mx.cwiseMax(p);
      sum += p.cast<double>();
    }
    cl.min = mn;
    cl.max = mx;
    sums[static_cast<std::size_t>(id)] = sum;
    cl.pixels += i - first;
  }
  for (std::size_t k = 0; k < out_.clusters.size(); ++k) {
    ObstacleCluster& cl = out_.clusters[k];
    cl.centroid = (sums[k] / static_cast<double>(cl.pixels)).cast<float>();
  }
}

// Ids of the input points, and the clusters' point counts.
void ObstacleClusterer::clusterPoints(const Result& res) {
  const RangeImage& img = res.image;
  const std::size_t n = static_cast<std::size_t>(img.rows()) * static_cast<std::size_t>(img.cols());
  const std::int32_t* const pc = out_.pixel_cluster.ptr<std::int32_t>();
  const auto& pix = img.point_pixel;
  out_.point_cluster.resize(pix.size());
  std::int32_t* const point_cluster = out_.point_cluster.data();
  if (img.identity && pix.size() == n) {
    // Point i is pixel i (invalid points are on invalid pixels, which are no members): the
    // pixel ids are the point ids, and a cluster has as many points as pixels.
    std::memcpy(point_cluster, pc, n * sizeof(std::int32_t));
    for (ObstacleCluster& cl : out_.clusters) cl.points = cl.pixels;
  } else {
    pointIds(pix.size(), pix.data(), pc, point_cluster);
    // Points per cluster: four interleaved counts (id + 1, so -1 counts too), so that a run of
    // one id does not wait on its own increments.
    const std::size_t bins = out_.clusters.size() + 1;
    point_count_.assign(4 * bins, 0);
    std::int32_t* const cnt = point_count_.data();
    const std::size_t np = pix.size();
    std::size_t i = 0;
    for (; i + 4 <= np; i += 4) {
      ++cnt[static_cast<std::size_t>(point_cluster[i] + 1)];
      ++cnt[bins + static_cast<std::size_t>(point_cluster[i + 1] + 1)];
      ++cnt[2 * bins + static_cast<std::size_t>(point_cluster[i + 2] + 1)];
      ++cnt[3 * bins + static_cast<std::size_t>(point_cluster[i + 3] + 1)];
    }
    for (; i < np; ++i) ++cnt[static_cast<std::size_t>(point_cluster[i] + 1)];
    for (std::size_t k = 0; k < out_.clusters.size(); ++k) {
      out_.clusters[k].points =
          static_cast<std::size_t>(cnt[k + 1]) + cnt[bins + k + 1] + cnt[2 * bins + k + 1] + cnt[3 * bins + k + 1];
    }
  }
}

}  // namespace hfsd
