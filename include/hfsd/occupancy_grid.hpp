// Free-space occupancy grid from one detector result (beyond the paper: its future work).
// Pure C++17 + Eigen, no ROS: the nodelet copies `FreeSpaceGrid::data` into a
// nav_msgs/OccupancyGrid as it is (same cell order and values).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "hfsd/free_space_detector.hpp"
#include "hfsd/stage_times.hpp"

namespace hfsd {

namespace detail {
class RayCaster;
}

/// Cell values, those of nav_msgs/OccupancyGrid.
enum GridCell : std::int8_t { kCellUnknown = -1, kCellFree = 0, kCellOccupied = 100 };

struct GridParams {
  float resolution = 0.10F;  ///< m per cell
  float size = 40.0F;        ///< m, side of the square grid (centred on the vehicle)
  /// Obstacle height band, m above the local ground (the last ground pixel below the obstacle
  /// in its image column): obstacle points outside it neither occupy a cell nor block a ray
  /// (a rack beam above the mast, debris flatter than min_height).
  float min_height = 0.05F;
  float max_height = 2.50F;
  /// false (default): a column frees nothing beyond its first blocking obstacle, even floor
  /// it sees over a low one (a bare pallet). true: floor seen beyond an obstacle is free again
  /// from its own return on; only the shadow (the floor the obstacle hides, which returns
  /// nothing) stays unknown. Use true when the sensor sees parts of its own vehicle, which
  /// would otherwise block every column (or drop them with min_range).
  bool see_over_obstacles = false;
  /// A drop deeper than this (m) where a column's ground ends (a loading dock edge, a pit,
  /// stairs down) occupies the edge cells; 0 = off: every gap between two ground returns of a
  /// column is freed and no edge is found (the grid of earlier releases).
  float drop_height = 0.15F;
  /// What terrain (ground labelled kTerrain: grass, soil) makes of a cell it frees: NotFree
  /// (default: occupied, 100, for forklifts and cars that must stay on paved ground), Cost
  /// (terrain_cost, 1-99: drivable at a cost, as costmap_2d reads an OccupancyGrid with
  /// trinary_costmap false) or Free (0, as paved ground: off-road vehicles). Occupied wins over
  /// terrain, terrain over free. Drops stay drops whatever the surface.
  enum class Terrain { Free, Cost, NotFree };
  Terrain terrain = Terrain::NotFree;
  int terrain_cost = 50;  ///< the cell value of terrain with Terrain::Cost, 1-99
};

const char* toString(GridParams::Terrain t);
/// Parse "free" / "cost" / "not_free"; throws InvalidInput naming the accepted values.
GridParams::Terrain parseGridTerrain(const std::string& s);

/// A drop edge found by the grid: the last ground return of a column before a drop (the edge
/// lies at most one beam spacing beyond it).
struct DropEdge {
  int row = 0, col = 0;                             ///< its pixel in Result::image
  Eigen::Vector3f point = Eigen::Vector3f::Zero();  ///< grid frame, m
  float depth = 0.0F;                               ///< m, how far the ground seen beyond lies below it
};

/// Returns an empty string when the grid parameters are usable, else what is wrong.
std::string checkGridParams(const GridParams& p);

/// A square grid of `width` x `height` cells, row-major with x fastest (cell (ix, iy) is
/// data[iy * width + ix]), cell (0, 0) covering [origin, origin + resolution) in x and y of
/// the grid frame (z up).
struct FreeSpaceGrid {
  int width = 0, height = 0;
  float resolution = 0.0F;
  Eigen::Vector2f origin = Eigen::Vector2f::Zero();  ///< grid frame, m, corner of cell (0, 0)
  std::vector<std::int8_t> data;                     ///< kCellUnknown / kCellFree / kCellOccupied

  /// The cell holding grid-frame (x, y); false when outside the grid.
  bool cellOf(float x, float y, int& ix, int& iy) const;
  /// Value at grid-frame (x, y); kCellUnknown outside the grid.
  std::int8_t at(float x, float y) const;
};

/// Builds the grid. Per image column, walked from the bottom row (nearest the vehicle) up,
/// like the detector's local method:
///  - an obstacle pixel whose height above the column's last ground pixel (Result::z_target;
///    before any ground pixel, Result::ground_height) lies in [min_height, max_height]
///    occupies its cell and blocks the column from its horizontal distance on;
///  - a ground pixel nearer than the column's first blocking obstacle frees the cells along
///    the segment from the previous free point of the column (the sensor's cell for the first)
///    to its own cell: the beam swept that floor and hit nothing in between;
///  - with GridParams::drop_height > 0, the segment between two consecutive ground returns of
///    a column is freed only when it fits continuous ground: the height change within
///    0.05 m + 0.12 m per m down and drop_height + 0.35 m per m up (the local walk's
///    tight_tolerance, down_slope and max_gradient defaults), and the gap no longer than 3 times the spacing the next
///    beam would leave on level ground at the previous return's height (the nearest point where a beam of the column
///    after it, whatever it returned, passed that height), + 0.3 m. Otherwise only the return's own
///    cell is freed and the gap stays unknown (nothing saw floor there). When the return (or an
///    obstacle pixel) beyond the gap lies more than drop_height below the previous one, the
///    ground ended in a drop: the cells from the previous return to where the beam passed its
///    height (the edge lies in between) are occupied and the return is listed in dropEdges();
///  - ground pixels beyond a blocking obstacle free nothing: behind an obstacle stays unknown
///    unless another column (or sensor) sees it (GridParams::see_over_obstacles: they free
///    their own cell and start a new segment, so only the obstacle's shadow stays unknown).
/// Occupied wins over free, free over unknown. Buffers are reused across calls.
class OccupancyGridBuilder {
 public:
  explicit OccupancyGridBuilder(const GridParams& params = GridParams());

  /// Throws InvalidInput (keeping the old ones) when the parameters are unusable.
  void setParams(const GridParams& params);
  const GridParams& params() const { return params_; }

  /// `sensor_to_grid` maps the sensor-frame image (Result::image) into the grid frame (z up);
  /// `centre` is the grid-frame point the grid is centred on (the vehicle), snapped so cell
  /// borders fall on multiples of the resolution (cells keep their place while the vehicle
  /// moves in a world-fixed grid frame). Heights come from the target frame of the detector
  /// (Result::z_target), so only x/y of the grid frame matter.
  const FreeSpaceGrid& build(const Result& result, const Eigen::Isometry3f& sensor_to_grid,
                             const Eigen::Vector2f& centre);

  const FreeSpaceGrid& grid() const { return grid_; }
  /// The drop edges of the last build() (empty with drop_height 0).
  const std::vector<DropEdge>& dropEdges() const { return edges_; }

  /// Wall time of each stage of the last build() (steady_clock, ms), for diagnostics and
  /// hfsd_bench: "clear" (grid geometry, marks cleared, per-column state), "walk" (the column
  /// walk, row by row, ray casting excluded), "rays" (the ray casting: cells freed along
  /// segments), "cells" (cell values from the marks).
  const StageTimes& stageMs() const { return stage_ms_; }

 private:
  // Scratch of the ray casting (src/core/grid_rays.hpp); a copy of the builder makes its own.
  struct RayScratch {
    RayScratch();
    ~RayScratch();
    RayScratch(const RayScratch&);
    RayScratch& operator=(const RayScratch&);
    std::unique_ptr<detail::RayCaster> caster;
    std::unique_ptr<detail::RayCaster> terrain;  // segments ending on terrain (GridParams::terrain)
  };

  // build()'s stages: clear (returns whether freed cells are split by surface), walk (with
  // the rays), cells.
  bool clearStage(const Result& result, const Eigen::Isometry3f& sensor_to_grid);
  void walkStage(const Result& result, const Eigen::Isometry3f& sensor_to_grid, bool split);
  void cellStage(bool split);
  // The walk: column c's ground ended in a drop before (x, y, z); (sx, sy) the sensor's cell.
  void markDrop(int c, float x, float y, float z, float sx, float sy);

  GridParams params_;
  FreeSpaceGrid grid_;
  // per cell: 1 where free (the first width x height bytes), then 1 where occupied (the next
  // width x height), then one spare byte (written for nothing: idle SIMD lanes, other pixels)
  std::vector<std::uint8_t> marks_;
  // per image column: last ground height (target frame), squared horizontal distance of the
  // nearest blocking obstacle, last free point (grid frame) and its cell
  // (and cell row); the last ground return's grid-frame z (NaN: none yet), its image row and
  // whether its drop edge is marked
  std::vector<float> col_ground_z_, col_block_, col_px_, col_py_, col_pz_;
  std::vector<std::int32_t> col_cell_, col_iv_, col_row_;
  std::vector<std::int32_t> col_edge_;
  std::vector<float> col_cross_;  // nearest distance a beam after the last ground return passed its height
  std::vector<float> col_pd_;     // horizontal distance of the last free point from the sensor
  std::vector<float> col_first_x_, col_first_y_, col_first_z_;  // the first return after it (z NaN: none)
  // one image row: grid frame x/y/z, squared horizontal distance, cell (-1:
  // outside) and cell row, the blocking distance of its in-band obstacles, the block seen by
  // each pixel, what the walk does with it
  std::vector<float> row_gx_, row_gy_, row_gz_, row_d2_, row_sq_, row_m_, row_blk_;
  std::vector<std::int32_t> row_cell_, row_iv_, row_mark_;
  std::vector<std::int32_t> row_flags_, row_cont_, row_seg_, row_special_, row_behind_;
  std::vector<DropEdge> edges_;
  cv::Mat ground_labels_;                // the labels with kTerrain as kGround: what the walk reads
  std::vector<std::uint8_t> terr_mark_;  // per cell (+1 spare): freed by a segment ending on terrain
  std::vector<std::int32_t> row_terr_seg_;
  RayScratch rays_;
  StageTimes stage_ms_;
};

/// The geometry (origin, size, resolution) of a grid of `params` centred on `centre`, cell
/// borders on multiples of the resolution; `data` all kCellUnknown.
void resetGrid(const GridParams& params, const Eigen::Vector2f& centre, FreeSpaceGrid& grid);

/// Fuses `src` into `dst` (several sensors, one grid): each dst cell takes the value of the
/// src cell holding its centre (moved by the inverse of `src_to_dst`, grid frame of src ->
/// grid frame of dst, planar part only), combined so that occupied wins over free and free
/// over unknown (values >= 50 count as occupied, 0-49 as free). Grids of the same geometry
/// and an identity transform combine cell by cell.
void fuseGrid(const FreeSpaceGrid& src, const Eigen::Isometry3f& src_to_dst, FreeSpaceGrid& dst);

}  // namespace hfsd
