// hfsd._hfsd: the ROS-free core (hfsd::FreeSpaceDetector, hfsd::OccupancyGridBuilder) and the
// file readers (hfsd_io) for Python and numpy. python/hfsd/__init__.py re-exports it as `hfsd`.
// Parameters go through the one parameter table (hfsd/param_table.hpp): names, types, ranges
// and messages are the table's.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Python.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <mutex>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/occupancy_grid.hpp"
#include "hfsd/param_table.hpp"
#include "ros/nodelet_params.hpp"
#include "io/kitti.hpp"
#include "io/pcd.hpp"
#include "python/alloc_count.hpp"

namespace py = pybind11;

namespace hfsd {
namespace python {
namespace {

// The table's rows a Python user sets: the detector's and the grid's. The ROS wrapper's own
// settings (frames, queues, tf) and the obstacle clusters (not computed here) do not apply.
bool usable(const ParamSpec& s) {
  const std::string g = s.group;
  return g == "detector" || g == "grid";
}

std::vector<std::string> usableNames() {
  std::vector<std::string> names;
  for (const ParamSpec& s : paramTable()) {
    if (usable(s)) names.emplace_back(s.name);
  }
  return names;
}

const char* typeName(ParamType t) {
  switch (t) {
    case ParamType::Double: return "float";
    case ParamType::Int: return "int";
    case ParamType::Bool: return "bool";
    case ParamType::String: return "str";
  }
  return "?";
}

// A parameter's value as the table's text, refusing a Python value of the wrong type.
std::string valueText(const ParamSpec& s, const py::handle& v) {
  const bool is_bool = py::isinstance<py::bool_>(v) || py::isinstance(v, py::module_::import("numpy").attr("bool_"));
  const auto wrong = [&] {
    return py::type_error(std::string(s.name) + ": expected " + typeName(s.type) + ", got " +
                          py::str(py::type::of(v).attr("__name__")).cast<std::string>() + " (" +
                          py::repr(v).cast<std::string>() + ")");
  };
  switch (s.type) {
    case ParamType::Bool:
      if (!is_bool) throw wrong();
      return py::bool_(py::reinterpret_borrow<py::object>(v)) ? "true" : "false";
    case ParamType::Int:
      if (is_bool || !py::hasattr(v, "__index__")) throw wrong();
      return py::str(py::int_(py::reinterpret_borrow<py::object>(v))).cast<std::string>();
    case ParamType::Double:
      if (is_bool || !(py::hasattr(v, "__float__") || py::hasattr(v, "__index__")) || py::isinstance<py::str>(v)) {
        throw wrong();
      }
      // repr of a Python float reads back exactly
      return py::repr(py::float_(py::reinterpret_borrow<py::object>(v))).cast<std::string>();
    case ParamType::String:
      if (!py::isinstance<py::str>(v)) throw wrong();
      return v.cast<std::string>();
  }
  throw wrong();
}

py::object typedValue(const ParamSpec& s, const std::string& text) {
  switch (s.type) {
    case ParamType::Double: return py::float_(std::stod(text));
    case ParamType::Int: return py::int_(std::stoll(text));
    case ParamType::Bool: return py::bool_(text == "true");
    case ParamType::String: return py::str(text);
  }
  return py::none();
}

std::string shapeText(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// How detect() reads one input array.
struct Input {
  py::array array;  // holds the memory while the detector reads it
  const std::uint8_t* data = nullptr;
  std::size_t available = 0;  // bytes readable from `data` on
  bool f64 = false, swapped = false;
  std::uint32_t height = 1, width = 0, channels = 3;
  py::ssize_t s_row = 0, s_point = 0, s_field = 0;  // byte strides
  std::vector<py::ssize_t> point_shape;             // shape of the per-point outputs
};

Input analyse(const py::object& points, const py::object& organized_shape) {
  py::module_ np = py::module_::import("numpy");
  if (!py::isinstance<py::array>(points)) {
    if (py::isinstance<py::str>(points) || py::isinstance<py::bytes>(points) || points.is_none()) {
      throw py::type_error("points: expected a numpy array of shape (N, 3|4|5) or (H, W, 3|4|5), got " +
                           py::str(py::type::of(points).attr("__name__")).cast<std::string>());
    }
  }
  Input in;
  in.array = py::reinterpret_borrow<py::array>(np.attr("asarray")(points));
  const py::array& a = in.array;
  const py::dtype dt = a.dtype();
  if (dt.kind() != 'f' || (dt.itemsize() != 4 && dt.itemsize() != 8)) {
    throw py::type_error("points: expected float32 or float64, got " + py::str(py::handle(dt)).cast<std::string>() +
                         " (convert with points.astype(numpy.float32))");
  }
  in.f64 = dt.itemsize() == 8;
  const char order = dt.attr("byteorder").cast<std::string>()[0];
  in.swapped = order == (py::module_::import("sys").attr("byteorder").cast<std::string>() == "little" ? '>' : '<');
  const py::ssize_t item = dt.itemsize();

  if (a.ndim() == 2) {
    const py::ssize_t n = a.shape(0), c = a.shape(1);
    if (c < 3 || c > 5) {
      throw py::value_error("points: expected shape (N, 3), (N, 4) or (N, 5) (x, y, z[, intensity[, ring]]), got " +
                            shapeText(a));
    }
    in.channels = static_cast<std::uint32_t>(c);
    in.s_point = a.strides(0);
    in.s_field = a.strides(1);
    in.point_shape = {n};
    if (organized_shape.is_none()) {
      in.height = 1;
      in.width = static_cast<std::uint32_t>(n);
    } else {
      std::vector<py::ssize_t> hw;
      try {
        hw = organized_shape.cast<std::vector<py::ssize_t>>();
      } catch (const py::cast_error&) {
        throw py::type_error("organized_shape: expected a pair of ints (H, W), got " +
                             py::repr(organized_shape).cast<std::string>());
      }
      if (hw.size() != 2 || hw[0] <= 0 || hw[1] <= 0 || hw[0] * hw[1] != n) {
        throw py::value_error("organized_shape " + py::repr(organized_shape).cast<std::string>() + " does not fit " +
                              std::to_string(n) + " points (H * W must equal N)");
      }
      in.height = static_cast<std::uint32_t>(hw[0]);
      in.width = static_cast<std::uint32_t>(hw[1]);
    }
    in.s_row = in.s_point * static_cast<py::ssize_t>(in.width);
  } else if (a.ndim() == 3) {
    const py::ssize_t c = a.shape(2);
    if (c < 3 || c > 5) {
      throw py::value_error("points: expected shape (H, W, 3|4|5) (x, y, z[, intensity[, ring]]), got " + shapeText(a));
    }
    if (!organized_shape.is_none()) {
      throw py::value_error("organized_shape is for (N, 3|4|5) arrays; an (H, W, 3|4|5) array is organized already");
    }
    in.channels = static_cast<std::uint32_t>(c);
    in.height = static_cast<std::uint32_t>(a.shape(0));
    in.width = static_cast<std::uint32_t>(a.shape(1));
    in.s_row = a.strides(0);
    in.s_point = a.strides(1);
    in.s_field = a.strides(2);
    in.point_shape = {a.shape(0), a.shape(1)};
  } else {
    throw py::value_error("points: expected shape (N, 3|4|5) or (H, W, 3|4|5), got " + shapeText(a));
  }
  if (a.size() == 0) throw py::value_error("points: empty array " + shapeText(a));
  if (static_cast<std::uint64_t>(in.height) * in.width >
          static_cast<std::uint64_t>(std::numeric_limits<std::int32_t>::max()) ||
      a.shape(0) > std::numeric_limits<std::int32_t>::max() ||
      (a.ndim() == 3 && a.shape(1) > std::numeric_limits<std::int32_t>::max())) {
    throw py::value_error("points: " + shapeText(a) + " holds more points than a range image can index");
  }

  in.data = static_cast<const std::uint8_t*>(a.data());
  // Bytes readable from `data`: the array's own extent, or up to the end of the contiguous
  // array it is a view of (a column slice of a wider array reads its rows' ends in place).
  const py::ssize_t span = (static_cast<py::ssize_t>(in.height) - 1) * in.s_row +
                           (static_cast<py::ssize_t>(in.width) - 1) * in.s_point +
                           (static_cast<py::ssize_t>(in.channels) - 1) * in.s_field + item;
  in.available = span > 0 ? static_cast<std::size_t>(span) : 0;
  py::object root = in.array;
  while (py::isinstance<py::array>(root.attr("base"))) root = root.attr("base");
  const py::array r = py::reinterpret_borrow<py::array>(root);
  if ((r.flags() & (py::array::c_style | py::array::f_style)) != 0) {
    const auto* begin = static_cast<const std::uint8_t*>(r.data());
    const std::uint8_t* end = begin + r.nbytes();
    if (in.data >= begin && in.data < end) {
      in.available = std::max(in.available, static_cast<std::size_t>(end - in.data));
    }
  }
  return in;
}

// The array read in place, when its layout is one a CloudView describes (float32 or float64,
// native byte order, positive strides, each point's fields inside its step).
bool inPlaceView(const Input& in, CloudView& v) {
  const auto fits = [](py::ssize_t s) { return s > 0 && s <= std::numeric_limits<std::int32_t>::max(); };
  if (in.swapped || !fits(in.s_point) || !fits(in.s_field) || !fits(in.s_row)) return false;
  v = CloudView();
  v.data = in.data;
  v.data_size = in.available;
  v.width = in.width;
  v.height = in.height;
  v.point_step = static_cast<std::uint32_t>(in.s_point);
  v.row_step = static_cast<std::uint32_t>(in.s_row);
  const FieldType t = in.f64 ? FieldType::Float64 : FieldType::Float32;
  const auto off = [&](int k) { return static_cast<std::uint32_t>(k * in.s_field); };
  v.x = {off(0), t, true};
  v.y = {off(1), t, true};
  v.z = {off(2), t, true};
  if (in.channels >= 4) v.intensity = {off(3), t, true};
  if (in.channels == 5) v.ring = {off(4), t, true};
  // Fields that overlap one another would not be x, y, z. The layouts checkCloud refuses are
  // sorted out first: its message would be built (allocated) for nothing.
  const std::uint64_t item = v.x.size();
  if (static_cast<std::uint64_t>(in.s_field) < item ||
      static_cast<std::uint64_t>(in.s_field) * (in.channels - 1) + item > v.point_step ||
      static_cast<std::uint64_t>(v.row_step) < static_cast<std::uint64_t>(v.width) * v.point_step ||
      static_cast<std::uint64_t>(v.row_step) * v.height > in.available) {
    return false;
  }
  return checkCloud(v).empty();
}

// Copies the array into `buf` as packed float32 (any strides, byte order).
void copyPacked(const Input& in, std::vector<float>& buf) {
  const std::size_t n = static_cast<std::size_t>(in.height) * in.width;
  buf.resize(n * in.channels);
  float* dst = buf.data();
  for (std::uint32_t r = 0; r < in.height; ++r) {
    for (std::uint32_t c = 0; c < in.width; ++c) {
      const std::uint8_t* p =
          in.data + static_cast<py::ssize_t>(r) * in.s_row + static_cast<py::ssize_t>(c) * in.s_point;
      for (std::uint32_t k = 0; k < in.channels; ++k, ++dst) {
        std::uint8_t b[8];
        const std::size_t size = in.f64 ? 8 : 4;
        std::memcpy(b, p + static_cast<py::ssize_t>(k) * in.s_field, size);
        if (in.swapped) {
          for (std::size_t i = 0; i < size / 2; ++i) std::swap(b[i], b[size - 1 - i]);
        }
        if (in.f64) {
          double d;
          std::memcpy(&d, b, 8);
          *dst = static_cast<float>(d);
        } else {
          std::memcpy(dst, b, 4);
        }
      }
    }
  }
}

Eigen::Isometry3f parseTransform(const py::object& m) {
  Eigen::Isometry3f t = Eigen::Isometry3f::Identity();
  if (m.is_none()) return t;
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(m);
  } catch (const py::error_already_set&) {
  }
  if (!a || a.ndim() != 2 || a.shape(0) != 4 || a.shape(1) != 4) {
    throw py::value_error("sensor_to_base: expected a 4x4 matrix (sensor frame -> base frame, z up), got " +
                          (a ? shapeText(a) : py::repr(m).cast<std::string>()));
  }
  Eigen::Matrix4d md;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) md(r, c) = a.at(r, c);
  }
  if (!md.allFinite()) throw py::value_error("sensor_to_base: the matrix holds NaN or Inf");
  if ((md.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-6) {
    throw py::value_error("sensor_to_base: the last row must be [0, 0, 0, 1]");
  }
  const Eigen::Matrix3d rot = md.topLeftCorner<3, 3>();
  if ((rot.transpose() * rot - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-4 || rot.determinant() <= 0) {
    throw py::value_error("sensor_to_base: the upper-left 3x3 block must be a rotation (no scale, shear or mirror)");
  }
  t.linear() = rot.cast<float>();
  t.translation() = md.topRightCorner<3, 1>().cast<float>();
  return t;
}

// A float as the shortest decimal that reads back as it (what the table's text would say).
double shortest(float v) {
  char b[32];
  for (int p = 6; p <= 9; ++p) {
    std::snprintf(b, sizeof b, "%.*g", p, static_cast<double>(v));
    if (std::strtof(b, nullptr) == v) break;
  }
  return std::strtod(b, nullptr);
}

struct PyGrid {
  py::array data;           // int8 (height, width): -1 unknown, 0 free, 100 occupied, terrain cost
  double resolution = 0.0;  // the float32 cell size as its shortest decimal (0.1, not 0.10000000149)
  py::tuple origin;         // (x, y) of cell (0, 0)'s corner in the base frame
  int width = 0, height = 0;
};

struct PyResult {
  py::array labels, ground, obstacle, drivable, height;
  py::object grid = py::none();
  std::size_t n_points = 0, n_ground = 0, n_terrain = 0, n_obstacle = 0, n_invalid = 0;
  float ground_height = 0.0F;
  bool copied = false;
};

// What the last detect() did without the GIL (for the tests).
struct CallStats {
  bool gil_held = true;
  std::size_t allocations = 0;
};

class Detector {
 public:
  explicit Detector(const py::kwargs& kwargs) : Detector(ParamSet(), kwargs) {}

  Detector(ParamSet set, const py::kwargs& kwargs) {
    for (const auto& item : kwargs) apply(set, item.first.cast<std::string>(), item.second);
    finish(set);
    set_ = set;
    detector_.setParams(params_);
    grid_.setParams(set_.grid);
  }

  py::dict params() const {
    py::dict d;
    for (const ParamSpec& s : paramTable()) {
      if (usable(s)) d[s.name] = typedValue(s, getParam(set_, s.name));
    }
    return d;
  }

  std::string repr() const {
    const ParamSet defaults;
    std::string out = "hfsd.Detector(";
    bool first = true;
    for (const ParamSpec& s : paramTable()) {
      if (!usable(s)) continue;
      const std::string v = getParam(set_, s.name);
      if (v == getParam(defaults, s.name)) continue;
      out += (first ? "" : ", ") + std::string(s.name) + "=" + py::repr(typedValue(s, v)).cast<std::string>();
      first = false;
    }
    return out + ")";
  }

  PyResult detect(const py::object& points, const py::object& sensor_to_base, const py::object& organized_shape,
                  bool with_grid) {
    const Input in = analyse(points, organized_shape);
    const Eigen::Isometry3f t = parseTransform(sensor_to_base);
    const std::size_t n = static_cast<std::size_t>(in.height) * in.width;

    // The returned arrays, allocated while the GIL is held; filled without it.
    PyResult out;
    py::array_t<std::uint8_t> labels(in.point_shape);
    py::array_t<bool> ground(in.point_shape), obstacle(in.point_shape), drivable(in.point_shape);
    py::array_t<float> height(in.point_shape);
    std::uint8_t* lab = labels.mutable_data();
    bool* gr = ground.mutable_data();
    bool* ob = obstacle.mutable_data();
    bool* dr = drivable.mutable_data();
    float* hg = height.mutable_data();

    std::string error;
    {
      py::gil_scoped_release release;
      // Never taken while holding the GIL (a thread holding it may wait for the GIL below).
      std::lock_guard<std::mutex> lock(mutex_);
      const std::size_t allocations_before = allocationCount();
      stats_.gil_held = PyGILState_Check() != 0;
      try {
        CloudView view;
        out.copied = !inPlaceView(in, view);
        if (out.copied) {
          copyPacked(in, copy_);
          view = packedFloatView(copy_.data(), n, in.channels, in.height);
          if (in.channels == 5) view.ring = {16, FieldType::Float32, true};
        }
        const Result& r = detector_.detect(view, t);
        std::memcpy(lab, r.point_labels.data(), n);
        for (std::size_t i = 0; i < n; ++i) {
          gr[i] = isGround(lab[i]);
          ob[i] = lab[i] == kObstacle;
          dr[i] = lab[i] == kGround;
        }
        heightAboveGround(view, r, t, hg);
        if (with_grid) grid_.build(r, t, Eigen::Vector2f::Zero());
        out.n_points = r.n_points;
        out.n_ground = r.n_ground;
        out.n_terrain = r.n_terrain;
        out.n_obstacle = r.n_obstacle;
        out.n_invalid = r.n_invalid;
        out.ground_height = r.ground_height;
      } catch (const InvalidInput& e) {
        error = e.what();
      }
      stats_.allocations = allocationCount() - allocations_before;
      if (error.empty() && with_grid) {
        // the grid's array, still under the lock (the builder's grid is this call's)
        py::gil_scoped_acquire acquire;
        const FreeSpaceGrid& g = grid_.grid();
        PyGrid pg;
        py::array_t<std::int8_t> cells({g.height, g.width});
        std::memcpy(cells.mutable_data(), g.data.data(), g.data.size());
        pg.data = cells;
        pg.resolution = shortest(g.resolution);
        pg.origin = py::make_tuple(shortest(g.origin.x()), shortest(g.origin.y()));
        pg.width = g.width;
        pg.height = g.height;
        out.grid = py::cast(std::move(pg));
      }
    }
    if (!error.empty()) throw py::value_error("points: " + error);

    out.labels = labels;
    out.ground = ground;
    out.obstacle = obstacle;
    out.drivable = drivable;
    out.height = height;
    return out;
  }

  py::dict lastCallStats() {
    CallStats st;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      st = stats_;
    }
    py::dict d;
    d["gil_held"] = st.gil_held;
    d["allocations"] = st.allocations;
    return d;
  }

 private:
  static void apply(ParamSet& set, const std::string& name, const py::handle& value) {
    const ParamSpec* s = findParam(name);
    if (!s && (nodeletParamTable().find(name) != nullptr || fusionParamTable().find(name) != nullptr)) {
      throw py::type_error("'" + name +
                           "' is a setting of the ROS nodelet's own (frames, queues, tf), not of the detector");
    }
    if (s && !usable(*s)) {
      throw py::type_error("'" + name + "' is a setting of the ROS nodelet's " +
                           (std::string(s->group) == "clusters"
                                ? "obstacle clusters, which the Python module does not compute"
                                : "own (frames, queues, tf), not of the detector"));
    }
    if (!s) {
      const std::vector<std::string> names = usableNames();
      const py::list close = py::module_::import("difflib").attr("get_close_matches")(name, names, 1);
      std::string hint = close.empty() ? std::string(" (hfsd.parameters() lists them)")
                                       : "; did you mean '" + close[0].cast<std::string>() + "'?";
      throw py::type_error("unknown parameter '" + name + "'" + hint);
    }
    const std::string text = valueText(*s, value);
    try {
      setParam(set, name, text);
    } catch (const InvalidInput& e) {
      throw py::value_error(e.what());
    }
  }

  void finish(const ParamSet& set) {
    const std::string problem = checkParamSet(set);
    if (!problem.empty()) throw py::value_error(problem);
    params_ = resolveSensor(set);
    params_.keep_normals = false;
  }

  // Per point, its height in the base frame above the local ground: the last ground pixel
  // below it in its image column (walked up from the bottom row, nearest the vehicle), the
  // estimated ground height at the vehicle before the first; NaN for invalid points. The
  // same as the `height` field of the nodelet's labelled output.
  void heightAboveGround(const CloudView& view, const Result& r, const Eigen::Isometry3f& t, float* out) {
    const RangeImage& img = r.image;
    const int rows = img.rows(), cols = img.cols();
    local_ground_.resize(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));
    for (int c = 0; c < cols; ++c) {
      float g = r.ground_height;
      for (int row = rows - 1; row >= 0; --row) {
        if (isGround(r.labels.at<std::uint8_t>(row, c))) g = r.z_target.at<float>(row, c);
        local_ground_[static_cast<std::size_t>(row) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c)] = g;
      }
    }
    const Eigen::Vector3d zrow = t.linear().row(2).transpose().cast<double>();
    const double tz = t.translation().z();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::size_t i = 0;
    for (std::uint32_t row = 0; row < view.height; ++row) {
      for (std::uint32_t c = 0; c < view.width; ++c, ++i) {
        const std::int32_t px = img.point_pixel[i];
        if (r.point_labels[i] == kInvalid || px < 0) {
          out[i] = nan;
          continue;
        }
        const std::uint8_t* p = view.point(row, c);
        const double z = zrow.dot(Eigen::Vector3d(readFieldDouble(p, view.x), readFieldDouble(p, view.y),
                                                  readFieldDouble(p, view.z))) +
                         tz;
        out[i] = static_cast<float>(z - local_ground_[static_cast<std::size_t>(px)]);
      }
    }
  }

  ParamSet set_;
  Params params_;
  FreeSpaceDetector detector_;
  OccupancyGridBuilder grid_;
  std::vector<float> copy_;          // input copy, when the array cannot be read in place
  std::vector<float> local_ground_;  // per pixel, for heightAboveGround
  CallStats stats_;
  mutable std::mutex mutex_;
};

// io::PackedPoints -> float32 (N, C) or (H, W, C), C = 4 with an intensity field.
py::array packedToArray(const io::PackedPoints& p, const std::string& path) {
  const io::PackedPoints::Field* f[4] = {p.field("x"), p.field("y"), p.field("z"), p.field("intensity")};
  for (int k = 0; k < 3; ++k) {
    if (!f[k]) throw io::DataError(path + ": no field '" + std::string(1, "xyz"[k]) + "'");
  }
  const std::size_t channels = f[3] ? 4 : 3;
  const std::size_t n = static_cast<std::size_t>(p.width) * p.height;
  std::vector<py::ssize_t> shape;
  if (p.height > 1) {
    shape = {p.height, p.width, static_cast<py::ssize_t>(channels)};
  } else {
    shape = {static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(channels)};
  }
  py::array_t<float> a(shape);
  float* dst = a.mutable_data();
  const auto read = [](const std::uint8_t* q, std::uint8_t type) -> float {
    switch (type) {
      case io::PackedPoints::INT8: {
        std::int8_t v;
        std::memcpy(&v, q, 1);
        return v;
      }
      case io::PackedPoints::UINT8: return *q;
      case io::PackedPoints::INT16: {
        std::int16_t v;
        std::memcpy(&v, q, 2);
        return v;
      }
      case io::PackedPoints::UINT16: {
        std::uint16_t v;
        std::memcpy(&v, q, 2);
        return v;
      }
      case io::PackedPoints::INT32: {
        std::int32_t v;
        std::memcpy(&v, q, 4);
        return static_cast<float>(v);
      }
      case io::PackedPoints::UINT32: {
        std::uint32_t v;
        std::memcpy(&v, q, 4);
        return static_cast<float>(v);
      }
      case io::PackedPoints::FLOAT64: {
        double v;
        std::memcpy(&v, q, 8);
        return static_cast<float>(v);
      }
      default: {
        float v;
        std::memcpy(&v, q, 4);
        return v;
      }
    }
  };
  for (std::uint32_t r = 0; r < p.height; ++r) {
    for (std::uint32_t c = 0; c < p.width; ++c) {
      const std::uint8_t* q =
          p.bytes.data() + static_cast<std::size_t>(r) * p.row_step + static_cast<std::size_t>(c) * p.point_step;
      for (std::size_t k = 0; k < channels; ++k) *dst++ = read(q + f[k]->offset, f[k]->datatype);
    }
  }
  return a;
}

}  // namespace
}  // namespace python
}  // namespace hfsd

PYBIND11_MODULE(_hfsd, m) {
  using namespace hfsd;
  using namespace hfsd::python;
  m.doc() = "H-FSD free-space / obstacle detection in LiDAR point clouds (the ROS-free C++ core).";

  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const io::DataError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const InvalidInput& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  m.attr("_COUNTS_ALLOCATIONS") = countsAllocations();  // Detector._last_call_stats()["allocations"] (tests)
  m.attr("INVALID") = static_cast<int>(kInvalid);
  m.attr("GROUND") = static_cast<int>(kGround);
  m.attr("OBSTACLE") = static_cast<int>(kObstacle);
  m.attr("TERRAIN") = static_cast<int>(kTerrain);

  m.def(
      "parameters",
      [] {
        py::list l;
        for (const ParamSpec& s : paramTable()) {
          if (!usable(s)) continue;
          py::dict d;
          d["name"] = s.name;
          d["type"] = typeName(s.type);
          d["default"] = typedValue(s, getParam(ParamSet(), s.name));
          d["unit"] = s.unit;
          if (s.type == ParamType::Double || s.type == ParamType::Int) {
            d["min"] = s.min;
            d["max"] = s.max;
          }
          if (*s.choices) {
            py::list c;
            std::string all = s.choices;
            std::size_t start = 0;
            while (true) {
              const std::size_t e = all.find('|', start);
              c.append(all.substr(start, e == std::string::npos ? std::string::npos : e - start));
              if (e == std::string::npos) break;
              start = e + 1;
            }
            d["choices"] = c;
          }
          d["group"] = s.group;
          d["meaning"] = s.meaning;
          l.append(d);
        }
        return l;
      },
      "The detector's and the grid's parameters (the package's parameter table without the ROS\n"
      "nodelet's own settings and its obstacle clusters): one dict per parameter with name, type,\n"
      "default, unit, min/max or choices, meaning.");

  py::class_<PyGrid>(m, "Grid", "Free-space occupancy grid in the base frame (nav_msgs/OccupancyGrid values).")
      .def_readonly("data", &PyGrid::data,
                    "int8 array (height, width), row-major with x fastest: data[iy, ix] is the cell at\n"
                    "x = origin[0] + (ix + 0.5) * resolution, y = origin[1] + (iy + 0.5) * resolution;\n"
                    "-1 unknown, 0 free, 100 occupied, 1-99 terrain with grid_terrain='cost'.")
      .def_readonly("resolution", &PyGrid::resolution, "m per cell")
      .def_readonly("origin", &PyGrid::origin, "(x, y) of the corner of cell (0, 0), m, base frame")
      .def_readonly("width", &PyGrid::width)
      .def_readonly("height", &PyGrid::height)
      .def_property_readonly(
          "extent",
          [](const PyGrid& g) {
            const double x0 = g.origin[0].cast<double>(), y0 = g.origin[1].cast<double>();
            return py::make_tuple(x0, x0 + g.width * g.resolution, y0, y0 + g.height * g.resolution);
          },
          "(x_min, x_max, y_min, y_max), m: matplotlib's imshow(data, origin='lower', extent=...)")
      .def("__repr__", [](const PyGrid& g) {
        return "<hfsd.Grid " + std::to_string(g.width) + " x " + std::to_string(g.height) + " cells of " +
               py::repr(py::float_(g.resolution)).cast<std::string>() + " m>";
      });

  py::class_<PyResult>(m, "Result", "What Detector.detect() found in one cloud (arrays in the input's point order).")
      .def_readonly(
          "labels", &PyResult::labels,
          "uint8 per point, shape (N,) or (H, W): 0 invalid, 1 ground (paved), 2 obstacle, 3 ground (terrain)")
      .def_readonly("ground", &PyResult::ground, "bool per point: labels 1 and 3")
      .def_readonly("obstacle", &PyResult::obstacle, "bool per point: label 2")
      .def_readonly("drivable", &PyResult::drivable, "bool per point: label 1 (ground without its terrain)")
      .def_readonly("height", &PyResult::height,
                    "float32 per point: height above the local ground (m, base frame), NaN for invalid points")
      .def_readonly("grid", &PyResult::grid, "the free-space Grid (None with detect(..., grid=False))")
      .def_readonly("n_points", &PyResult::n_points)
      .def_readonly("n_ground", &PyResult::n_ground, "points labelled 1 or 3")
      .def_readonly("n_terrain", &PyResult::n_terrain, "points labelled 3")
      .def_readonly("n_obstacle", &PyResult::n_obstacle)
      .def_readonly("n_invalid", &PyResult::n_invalid)
      .def_readonly("ground_height", &PyResult::ground_height, "estimated ground height at the vehicle, m, base frame")
      .def_readonly("copied", &PyResult::copied, "True when the input had to be copied (see Detector.detect)")
      .def("__repr__", [](const PyResult& r) {
        return "<hfsd.Result points=" + std::to_string(r.n_points) + " ground=" + std::to_string(r.n_ground) +
               " obstacles=" + std::to_string(r.n_obstacle) + " invalid=" + std::to_string(r.n_invalid) + ">";
      });

  py::class_<Detector>(m, "Detector",
                       "Detector(**params): the H-FSD ground / obstacle detector.\n\n"
                       "Keyword arguments are the parameters of hfsd.parameters() (the package's parameter\n"
                       "table, e.g. method='local', sensor='kitti', max_range=80.0, grid_resolution=0.2).\n"
                       "An unknown name raises TypeError (with the nearest known name); a value of the wrong\n"
                       "type TypeError; a value out of range, not among the choices, or parameters that do\n"
                       "not fit together ValueError naming the parameter.\n\n"
                       "Reuse one Detector for a stream of clouds: its buffers are kept, so a cloud of the\n"
                       "same size allocates nothing but the returned arrays. detect() releases the GIL;\n"
                       "calls from several threads on one Detector take turns.")
      .def(py::init<const py::kwargs&>())
      .def_property_readonly("params", &Detector::params, "the current parameters as a dict")
      .def("detect", &Detector::detect, py::arg("points"), py::arg("sensor_to_base") = py::none(),
           py::arg("organized_shape") = py::none(), py::arg("grid") = true,
           "detect(points, sensor_to_base=None, organized_shape=None, grid=True) -> Result\n\n"
           "points: float32 or float64 array, (N, 3|4|5) or organized (H, W, 3|4|5) (rows = beams,\n"
           "  e.g. an Ouster scan), columns x, y, z[, intensity[, ring]] in the sensor frame, metres.\n"
           "  No return = NaN or (0, 0, 0). Intensity (any scale) feeds the terrain cue; ring (the\n"
           "  beam index, a whole number) gives an unorganized cloud its image rows\n"
           "  (row_source 'ring', or 'auto' when every ring is a row).\n"
           "  The array is read in place, without a copy, when it is float32 or float64 in native\n"
           "  byte order with positive strides (C-contiguous arrays, row slices such as p[::2],\n"
           "  column slices of wider arrays such as p[:, :4]); otherwise (Fortran order, negative\n"
           "  strides, byte-swapped data) it is copied once into a float32 buffer the Detector\n"
           "  reuses. Result.copied tells which. Do not modify the array during the call.\n"
           "sensor_to_base: 4x4 rigid transform, sensor frame -> a base frame whose z is up;\n"
           "  default identity (then heights are relative to the sensor).\n"
           "organized_shape: (H, W) to treat an (N, 3|4|5) array with N = H * W as organized.\n"
           "grid: also build the free-space grid (Result.grid).\n"
           "Raises TypeError for a non-float array, ValueError for a bad shape or transform.")
      .def("_last_call_stats", &Detector::lastCallStats,
           "For tests: whether the last detect() held the GIL and how many C++ allocations it made while computing.")
      .def("__repr__", &Detector::repr);

  m.def(
      "read_kitti_bin",
      [](const std::string& path) {
        const std::vector<float> v = io::readKittiBin(path);
        py::array_t<float> a({static_cast<py::ssize_t>(v.size() / 4), static_cast<py::ssize_t>(4)});
        std::memcpy(a.mutable_data(), v.data(), v.size() * sizeof(float));
        return a;
      },
      py::arg("path"), "A KITTI .bin scan as a float32 (N, 4) array (x, y, z, remission). OSError on a bad file.");
  m.def(
      "read_pcd", [](const std::string& path) { return packedToArray(io::readPcd(path), path); }, py::arg("path"),
      "A PCD file as float32 (N, 3|4), or (H, W, 3|4) when organized: x, y, z[, intensity].\n"
      "OSError on a file that is missing or not a PCD PCL can read as declared.");
}
