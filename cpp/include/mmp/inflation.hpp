#pragma once
// The robot's size on an occupancy grid: an exact Euclidean distance
// transform and Nav2's inflation costs (docs/design.md section 14.1).
//
// Distances run from each cell centre to the nearest blocked cell centre
// (0 on a blocked cell, +inf on a map without one), times the resolution
// (metres per cell; 1 = cells). The transform is Felzenszwalb and
// Huttenlocher's: a pass down the columns, then per row the lower envelope of
// the parabolas (x - q)^2 + g(q)^2, all in exact integer arithmetic; linear
// in the cells, and beyond the W x H float32 output it needs O(W) scratch.
//
// Inflation as Nav2's inflation layer and Smac 2D planner, with d that
// distance: d <= robot_radius -> blocked (+inf); robot_radius < d <=
// inflation_radius -> 1 + cost_travel_multiplier * c / 252 with
// c = 252 exp(-cost_scaling_factor (d - robot_radius)); beyond -> 1.
// The costs are a per-cell travel cost (finite and >= 1 where traversable,
// +inf where blocked), laid out [y][x] row-major.
#include <cstdint>
#include <vector>

#include "mmp/grid.hpp"

namespace mmp {

// Nav2's parameter names and defaults (nav2_costmap_2d's inflation layer,
// nav2_smac_planner's cost_travel_multiplier). robot_radius is Nav2's
// inscribed radius; radii are in the resolution's unit.
struct InflationOptions {
  double robot_radius = 0.0;
  double inflation_radius = 0.55;
  double cost_scaling_factor = 10.0;
  double cost_travel_multiplier = 2.0;
  double resolution = 1.0;  // metres per cell (a map with a frame); 1 = cells
};

// InputError, one line, for a radius or factor that is negative or not
// finite, inflation_radius < robot_radius, cost_travel_multiplier above
// kMaxCostTravelMultiplier, or a resolution outside [kMinResolution,
// kMaxResolution].
void check_inflation_options(const InflationOptions& options);
// The multiplier's part of it, shared with a saved costmap's values (costmap_file.hpp).
void check_cost_travel_multiplier(double cost_travel_multiplier);
// Where every distance of the largest map stays a normal, finite float32.
inline constexpr double kMinResolution = 1e-9;
inline constexpr double kMaxResolution = 1e9;
// A band cell's cost stays finite in float32 (a larger multiplier made it
// +inf, i.e. blocked), and so does a path's sum of them on the largest map.
inline constexpr double kMaxCostTravelMultiplier = 1e6;

// A read-only W x H occupancy mask, row-major, `row_stride` bytes per row,
// nonzero = blocked. A Grid's own cells are one (mask_of); so is a NumPy
// bool or uint8 array with contiguous rows.
struct MaskView {
  const std::uint8_t* data = nullptr;
  std::int64_t width = 0;
  std::int64_t height = 0;
  std::int64_t row_stride = 0;
};
MaskView mask_of(const Grid& grid);

// Write W * H float32 values [y][x] to `out` (which must hold that many).
// InputError for a map size outside the limits (limits.hpp), a row stride
// below the width, or a bad option; nothing is written then.
void distance_transform(const MaskView& mask, double resolution, float* out);
void inflate(const MaskView& mask, const InflationOptions& options, float* out);

std::vector<float> distance_transform(const Grid& grid, double resolution = 1.0);
std::vector<float> inflate(const Grid& grid, const InflationOptions& options);

// The travel cost of a cell at distance d (the rule above; d = +inf gives 1).
float inflation_cost(double distance, const InflationOptions& options);

}  // namespace mmp
