#pragma once
// A map and its queries as the loaders return them (io.hpp lists the
// formats; docs/design.md section 4).
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "mmp/compat.hpp"
#include "mmp/grid.hpp"
#include "mmp/map_frame.hpp"
#include "mmp/obstacles.hpp"

namespace mmp {

struct Query {
  Cell start;
  Cell goal;
  double optimal_length = std::numeric_limits<double>::quiet_NaN();  // .scen only
};

struct Scene {
  Grid grid;
  std::string name;             // map id, file name, or "map_N" inside an environment list
  std::string format;           // "llm-astar", "query", "scene", "movingai", "ros"
  bool has_barriers = false;    // barrier lists describe the map (else only occupancy)
  Compat compat = Compat::Off;  // the mode the map was loaded in (compat.hpp, rule 1)
  // [y, x_start, x_end] and [x, y_start, y_end] as the file gives them (the
  // text the LLM reads), zero-length ones too even where compat leaves them
  // off the grid.
  std::vector<Barrier> horizontal;
  std::vector<Barrier> vertical;
  std::vector<IrregularObstacle> irregular;
  std::vector<Query> queries;
  std::optional<MapFrame> frame;  // ROS maps with resolution and origin (map_frame.hpp)
  // ROS maps: 1 where the image left the cell unknown (neither free nor
  // occupied, whatever UnknownRule made of it), row-major width x height;
  // empty for other formats.
  std::vector<std::uint8_t> unknown_mask;

  // Was the cell unknown in the map's image? False outside the map.
  bool cell_unknown(const Cell& c) const {
    return !unknown_mask.empty() && grid.in_bounds(c) &&
           unknown_mask[static_cast<std::size_t>(c.y()) * static_cast<std::size_t>(grid.width()) + c.x()] != 0;
  }
};

}  // namespace mmp
