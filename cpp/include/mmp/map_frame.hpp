#pragma once
// A map's world frame (ROS map_server; docs/design.md section 4, "World
// frame"): metres per cell and the world position of the lower-left corner of
// the lower-left cell; x to the right, y up. Cell row 0 is the image's top
// row, the highest y, so nothing is flipped. The same rule as Python's
// Scene.to_world / Scene.to_cell (python/mmp_astar/maps.py):
//   to_world(x, y) = origin + ((x + 0.5) * res, (H - 1 - y + 0.5) * res), the centre;
//   to_cell(wx, wy) = (floor((wx - ox) / res), H - 1 - floor((wy - oy) / res)),
//   each cell covering [left, right) x [bottom, top). The floors are exact on
//   the decimals the numbers were typed as (each double read as the shortest
//   decimal that gives it back, Python's repr), so -1.85 m on a map with
//   origin -2.0 and resolution 0.05 is cell 3, not 2 as the double quotient
//   2.9999999999999996 gives; where a scaled decimal needs more than 18
//   digits the double quotient is floored (design.md section 4).
#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "mmp/grid.hpp"

namespace mmp {

struct MapFrame {
  double resolution = 1.0;  // metres per cell, finite and > 0
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  std::int32_t width = 0;  // the map's size in cells
  std::int32_t height = 0;

  // The centre of a cell in metres; InputError when the cell is outside the map.
  Eigen::Vector2d to_world(const Cell& cell, const std::string& map_name) const;
  // The cell holding a point in metres; InputError "world point (x, y) m is
  // outside the map NAME (x in [..), y in [..))" for a point outside the map
  // (non-finite coordinates included).
  Cell to_cell(const Eigen::Vector2d& point, const std::string& map_name) const;
};

// "X,Y" in metres as --start, --goal and --waypoints give them with --frame
// world: two finite decimal numbers (map_frame.cpp); InputError
// "FLAG 'TEXT' is not X,Y in metres (two finite numbers)" otherwise.
Eigen::Vector2d parse_world_point(const std::string& text, const std::string& flag);

}  // namespace mmp
