// Sensor presets and the per-pixel ray caster with its noise models.
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "hfsd/range_image.hpp"
#include "sim/simulate.hpp"

namespace hfsd {
namespace sim {

namespace {

constexpr float kDeg = static_cast<float>(M_PI) / 180.0F;

// Independent random streams per effect, so enabling one effect does not reshuffle another.
enum Stream : std::uint32_t { kDropoutStream = 1, kReflectStream = 2, kNoiseStream = 3 };

std::mt19937 stream(std::uint32_t seed, Stream which) {
  std::seed_seq seq{seed, static_cast<std::uint32_t>(which), 0x68667364U /* "hfsd" */};
  return std::mt19937(seq);
}

// Diffuse reflectivity per class: only needs to be plausible and label-dependent.
float reflectivity(std::uint32_t label) {
  switch (label) {
    case kRoad: return 0.25F;
    case kSidewalk: return 0.35F;
    case kTerrain: return 0.45F;  // grass returns more than asphalt (KITTI: about twice)
    case kOtherGround: return 0.30F;
    case kBuilding: return 0.50F;
    case kOtherStructure: return 0.45F;
    case kPerson: return 0.40F;
    case kCar: return 0.70F;
    case kOtherObject: return 0.55F;
    default: return 0.30F;
  }
}

struct PixelHit {
  float t = 0.0F;  // 0: no return
  std::uint32_t label = kUnlabeled;
  float cos_incidence = 0.0F;
  bool ground = false;
  Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();  // world frame
};

SensorSpec spec(const std::string& name, int rows, int cols, float up, float down, Layout layout) {
  SensorSpec s;
  s.name = name;
  s.model.rows = rows;
  s.model.cols = cols;
  s.model.fov_up_deg = up;
  s.model.fov_down_deg = down;
  s.layout = layout;
  return s;
}

void checkOptions(const SensorSpec& sensor, const SimOptions& o) {
  const auto& m = sensor.model;
  if (m.rows <= 0 || m.cols <= 0 || m.rows > 65535 || m.cols > 65535)
    throw std::invalid_argument("sensor: rows and cols must be in [1, 65535]");
  if (!(m.fov_up_deg > m.fov_down_deg)) throw std::invalid_argument("sensor: fov_up_deg must exceed fov_down_deg");
  if (!(o.dropout_prob >= 0.0F && o.dropout_prob <= 1.0F))
    throw std::invalid_argument("dropout_prob must be in [0, 1]");
  if (!(o.range_noise_sigma >= 0.0F)) throw std::invalid_argument("range_noise_sigma must be >= 0");
  if (o.n_below_floor < 0) throw std::invalid_argument("n_below_floor must be >= 0");
  if (!(o.max_range > 0.0F)) throw std::invalid_argument("max_range must be > 0");
}

}  // namespace

std::vector<std::string> sensorSpecNames() {
  return {"hdl64", "os0-128", "os1-128", "os0-64", "vlp16", "pandar64", "pandar40p", "vlp32c", "hdl32", "os1-32-g"};
}

SensorSpec sensorSpec(const std::string& name) {
  if (name == "hdl64" || name == "kitti") return spec("hdl64", 64, 2048, 2.0F, -24.9F, Layout::Unorganized);
  if (name == "os0-128") return spec(name, 128, 2048, 45.0F, -45.0F, Layout::Organized);
  if (name == "os1-128") return spec(name, 128, 2048, 22.5F, -22.5F, Layout::Organized);
  if (name == "os0-64") return spec(name, 64, 2048, 45.0F, -45.0F, Layout::Organized);
  if (name == "vlp16") return spec(name, 16, 1800, 15.0F, -15.0F, Layout::Unorganized);
  if (name == "pandar64" || name == "pandar40p" || name == "vlp32c" || name == "hdl32" || name == "os1-32-g") {
    // uneven beams: the detector preset's beam table, one ray row per beam, unorganized
    SensorSpec s;
    s.name = name;
    s.model = hfsd::sensorPreset(name);
    s.layout = Layout::Unorganized;
    return s;
  }
  std::string known;
  for (const auto& n : sensorSpecNames()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown sensor '" + name + "' (known: " + known + ", kitti)");
}

SensorSpec customSensor(int rows, int cols, float fov_up_deg, float fov_down_deg, Layout layout) {
  return spec("custom-" + std::to_string(rows) + "x" + std::to_string(cols), rows, cols, fov_up_deg, fov_down_deg,
              layout);
}

Eigen::Isometry3f sensorToBase(const SimOptions& o) {
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  t.translate(Eigen::Vector3f(o.mount_x, o.mount_y, o.mount_height));
  t.rotate(Eigen::AngleAxisf(o.yaw_deg * kDeg, Eigen::Vector3f::UnitZ()) *
           Eigen::AngleAxisf(o.pitch_deg * kDeg, Eigen::Vector3f::UnitY()) *
           Eigen::AngleAxisf(o.roll_deg * kDeg, Eigen::Vector3f::UnitX()));
  return t;
}

SimCloud simulate(const Scene& scene, const SensorSpec& sensor, const SimOptions& options) {
  checkOptions(sensor, options);
  const hfsd::SphericalProjection proj(sensor.model);
  const int rows = sensor.model.rows;
  const int cols = sensor.model.cols;
  const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);

  const Eigen::Isometry3f sensor_to_base = sensorToBase(options);
  const Eigen::Isometry3f sensor_to_world = options.base_to_world * sensor_to_base;
  const Eigen::Matrix3f rot = sensor_to_world.linear();
  const Eigen::Vector3f origin = sensor_to_world.translation();

  // Per-row and per-column trigonometry: the direction of pixel (r, c) factorises.
  std::vector<float> cos_t(static_cast<std::size_t>(rows)), sin_t(cos_t.size());
  std::vector<float> cos_p(static_cast<std::size_t>(cols)), sin_p(cos_p.size());
  for (int r = 0; r < rows; ++r) {
    float phi, theta;
    proj.pixelToAngles(r, 0, phi, theta);
    cos_t[static_cast<std::size_t>(r)] = std::cos(theta);
    sin_t[static_cast<std::size_t>(r)] = std::sin(theta);
  }
  for (int c = 0; c < cols; ++c) {
    float phi, theta;
    proj.pixelToAngles(0, c, phi, theta);
    cos_p[static_cast<std::size_t>(c)] = std::cos(phi);
    sin_p[static_cast<std::size_t>(c)] = std::sin(phi);
  }
  auto sensorDir = [&](std::size_t i) {
    const std::size_t r = i / static_cast<std::size_t>(cols), c = i % static_cast<std::size_t>(cols);
    return Eigen::Vector3f(cos_t[r] * cos_p[c], cos_t[r] * sin_p[c], sin_t[r]);
  };

  // 1. Geometry (with random dropouts).
  std::vector<PixelHit> px(n);
  std::mt19937 drop_rng = stream(options.seed, kDropoutStream);
  std::uniform_real_distribution<float> unit(0.0F, 1.0F);
  for (std::size_t i = 0; i < n; ++i) {
    if (options.dropout_prob > 0.0F && unit(drop_rng) < options.dropout_prob) continue;
    const Eigen::Vector3f d = rot * sensorDir(i);
    Hit hit;
    if (!scene.raycast(origin, d, options.max_range, hit)) continue;
    PixelHit& p = px[i];
    p.t = hit.t;
    p.label = hit.label;
    p.cos_incidence = std::fabs(hit.normal.dot(d));
    p.ground = hit.ground;
    p.normal = hit.normal;
  }

  // 2. Wet-floor reflections: the beam bounces off the ground and the sensor reports the
  // mirror image of whatever the bounce hits, i.e. a point on the same ray below the floor.
  if (options.n_below_floor > 0) {
    std::vector<std::size_t> cand;
    for (std::size_t i = 0; i < n; ++i)
      if (px[i].t > 0.0F && px[i].ground && px[i].t < options.max_range - 0.5F) cand.push_back(i);
    std::mt19937 rng = stream(options.seed, kReflectStream);
    const std::size_t k = std::min(cand.size(), static_cast<std::size_t>(options.n_below_floor));
    for (std::size_t j = 0; j < k; ++j) {  // partial Fisher-Yates: k distinct pixels
      std::swap(cand[j], cand[std::uniform_int_distribution<std::size_t>(j, cand.size() - 1)(rng)]);
      PixelHit& p = px[cand[j]];
      const Eigen::Vector3f d = rot * sensorDir(cand[j]);
      const Eigen::Vector3f at = origin + p.t * d;
      const Eigen::Vector3f bounce = d - 2.0F * d.dot(p.normal) * p.normal;
      const float budget = options.max_range - p.t;
      Hit second;
      float s = std::uniform_real_distribution<float>(0.5F, 3.0F)(rng);  // drawn always: stable stream
      if (scene.raycast(at + 1e-3F * p.normal, bounce, budget, second)) s = second.t;
      p.t += std::min(std::max(s, 0.05F), budget);
      p.label = kOutlier;
      p.cos_incidence *= 0.5F;  // a weak second-bounce return
      p.ground = false;
    }
  }

  // 3. Range noise along the ray.
  if (options.range_noise_sigma > 0.0F) {
    std::mt19937 rng = stream(options.seed, kNoiseStream);
    std::normal_distribution<float> noise(0.0F, options.range_noise_sigma);
    for (auto& p : px)
      if (p.t > 0.0F) p.t = std::max(p.t + noise(rng), 0.01F);
  }

  // 4. Output in the sensor's layout.
  SimCloud cloud;
  cloud.sensor_to_base = sensor_to_base;
  cloud.base_to_world = options.base_to_world;
  cloud.model = sensor.model;
  const bool organized = sensor.layout == Layout::Organized;
  cloud.points.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const PixelHit& p = px[i];
    if (p.t <= 0.0F && !organized) continue;
    SimPoint q;
    q.ring = static_cast<std::uint16_t>(i / static_cast<std::size_t>(cols));
    q.col = static_cast<std::uint16_t>(i % static_cast<std::size_t>(cols));
    if (p.t > 0.0F) {
      const Eigen::Vector3f v = sensorDir(i) * p.t;
      q.x = v.x();
      q.y = v.y();
      q.z = v.z();
      q.intensity = std::min(1.0F, reflectivity(p.label) * (0.2F + 0.8F * p.cos_incidence));
      q.range_mm = static_cast<std::uint32_t>(std::lround(p.t * 1000.0F));
      q.label = p.label;
    }
    cloud.points.push_back(q);
  }
  if (organized) {
    cloud.width = static_cast<std::uint32_t>(cols);
    cloud.height = static_cast<std::uint32_t>(rows);
  } else {
    cloud.width = static_cast<std::uint32_t>(cloud.points.size());
    cloud.height = 1;
  }
  return cloud;
}

}  // namespace sim
}  // namespace hfsd
