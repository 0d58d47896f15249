#include "mmp/map_frame.hpp"

#include <cmath>

#include "mmp/errors.hpp"
#include "mmp/text_rules.hpp"

namespace mmp {

using text::format_g;

Eigen::Vector2d MapFrame::to_world(const Cell& cell, const std::string& map_name) const {
  if (!(cell.x() >= 0 && cell.x() < width && cell.y() >= 0 && cell.y() < height)) {
    throw InputError("cell (" + std::to_string(cell.x()) + ", " + std::to_string(cell.y()) + ") is outside the " +
                     std::to_string(width) + " x " + std::to_string(height) + " map " + map_name);
  }
  // Written term by term as maps.py computes it, so both give the same doubles.
  const double x = origin.x() + (static_cast<double>(cell.x()) + 0.5) * resolution;
  const double y = origin.y() + (static_cast<double>(height - 1 - cell.y()) + 0.5) * resolution;
  return Eigen::Vector2d(x, y);
}

Cell MapFrame::to_cell(const Eigen::Vector2d& point, const std::string& map_name) const {
  // Compared as doubles: a quotient past the int range (or inf, NaN) is outside, never converted.
  const double col = std::floor((point.x() - origin.x()) / resolution);
  const double up = std::floor((point.y() - origin.y()) / resolution);
  if (!(col >= 0 && col < width && up >= 0 && up < height)) {
    const double x1 = origin.x() + width * resolution, y1 = origin.y() + height * resolution;
    throw InputError("world point (" + format_g(point.x()) + ", " + format_g(point.y()) + ") m is outside the map " +
                     map_name + " (x in [" + format_g(origin.x()) + ", " + format_g(x1) + "), y in [" +
                     format_g(origin.y()) + ", " + format_g(y1) + "))");
  }
  return Cell(static_cast<std::int32_t>(col), height - 1 - static_cast<std::int32_t>(up));
}

}  // namespace mmp
