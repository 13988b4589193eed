// Simulated frames for the tools (--sim).
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "tools/eval/errors.hpp"
#include "tools/eval/frame.hpp"

#include "sim/simulator.hpp"

namespace hfsd {
namespace eval {

Frame simulateFrame(const SimRequest& req) {
  sim::Scene scene;
  sim::SensorSpec spec;
  try {
    scene = sim::makeScene(req.scene, req.seed);
    spec = sim::sensorSpec(req.sensor);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--sim: ") + e.what());
  }
  sim::SimOptions opt;
  opt.seed = req.seed + static_cast<std::uint32_t>(req.index);
  opt.base_to_world = Eigen::Isometry3f::Identity();
  opt.base_to_world.translation() = Eigen::Vector3f(static_cast<float>(req.index) * req.step_m, 0.0F, 0.0F);
  if (req.mount_height > 0.0F) opt.mount_height = req.mount_height;
  const sim::SimCloud cloud = sim::simulate(scene, spec, opt);

  // Organized (Ouster) clouds in the ouster-ros layout, unorganized (KITTI-like) in 16 bytes.
  const sim::PointLayout layout = cloud.organized() ? sim::PointLayout::OusterRos48 : sim::PointLayout::Kitti16;
  auto packed = std::make_shared<sim::PackedCloud>(sim::pack(cloud, layout));

  Frame f;
  char name[96];
  std::snprintf(name, sizeof name, "%s_%s_%03d", req.scene.c_str(), req.sensor.c_str(), req.index);
  f.name = name;
  f.view = packed->view();
  f.labels.reserve(cloud.points.size());
  for (const sim::SimPoint& p : cloud.points) f.labels.push_back(p.label);
  f.sensor_to_target = cloud.sensor_to_base;
  if (!std::isnan(req.given_height)) f.sensor_to_target.translation().z() = req.given_height;
  f.has_sensor_model = true;
  f.sensor_model = cloud.model;
  f.points = packed;
  if (f.labels.size() != f.view.size()) {
    throw EvalError("simulator returned " + std::to_string(f.labels.size()) + " labels for " +
                    std::to_string(f.view.size()) + " points");
  }
  return f;
}

}  // namespace eval
}  // namespace hfsd
