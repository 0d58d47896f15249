#pragma once
// Obstacles and their rasterisation onto a Grid.
//
// Barriers are the LLM-A* text format: a horizontal barrier [y, x_start, x_end]
// blocks (x, y) for x_start <= x <= x_end, a vertical barrier [x, y_start, y_end]
// blocks (x, y) for y_start <= y <= y_end; both ends included, clipped to the map.
//
// Irregular obstacles (polygons, circles, cell masks) live in continuous map
// coordinates where cell (x, y) is the unit square centred at (x, y). They are
// rasterised conservatively: a cell is blocked when the shape meets the open
// cell square. Each has a skeleton, one horizontal and one vertical barrier
// through its centroid spanning its blocked cells, which is what the LLM sees.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "mmp/grid.hpp"

namespace mmp {

struct Barrier {
  std::int32_t line = 0;  // y of a horizontal barrier, x of a vertical one
  std::int32_t from = 0;  // first cell along the barrier (inclusive)
  std::int32_t to = 0;    // last cell along the barrier (inclusive)
};

void block_horizontal(Grid& grid, const Barrier& b);
void block_vertical(Grid& grid, const Barrier& b);

struct IrregularObstacle {
  enum class Kind { Polygon, Circle, Mask };
  Kind kind = Kind::Polygon;
  std::vector<Eigen::Vector2d> vertices;  // Polygon
  Eigen::Vector2d center{0.0, 0.0};       // Circle centre; centroid for every kind
  double radius = 0.0;                    // Circle
  std::vector<Cell> cells;                // blocked cells inside the map, row-major order
  Barrier skeleton_horizontal;            // [y, x_start, x_end]
  Barrier skeleton_vertical;              // [x, y_start, y_end]
};

const char* kind_name(IrregularObstacle::Kind kind);

// Builders validate the shape (finite coordinates, >= 3 vertices, radius > 0,
// vertex and cell limits) and throw InputError naming what is wrong. The map
// size clips the rasterised cells; a shape entirely outside the map is an error.
IrregularObstacle make_polygon(std::vector<Eigen::Vector2d> vertices, std::int32_t width, std::int32_t height);
IrregularObstacle make_circle(const Eigen::Vector2d& center, double radius, std::int32_t width, std::int32_t height);
IrregularObstacle make_mask(const std::vector<Cell>& cells, std::int32_t width, std::int32_t height);

void block_obstacle(Grid& grid, const IrregularObstacle& obstacle);

}  // namespace mmp
