#pragma once
// Per-cell travel costs of one map (docs/design.md section 5.9): a move
// costs its step length (1, or sqrt 2 diagonally) times the cost of the cell
// it enters, pyastar2d's and tcod's convention. A traversable cell costs a
// finite value >= 1; +inf blocks a cell (pyastar2d's obstacle value, and
// what mmp_astar.inflate gives inside the robot's radius), on top of the
// grid's own blocked cells, which stay blocked whatever their cost says.
//
// Kept as float32 in the grid's padded layout (4 bytes a padded cell), so
// the search reads a cell's cost at the index it already has. Immutable once
// built: share it across grids and threads freely.
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace mmp {

class Grid;

class CellCosts {
 public:
  // From the W x H values of `grid`'s shape, row y at data[y * row_stride]
  // (in floats). A cell free in the grid must cost >= 1 or +inf (NaN, a
  // value below 1 or -inf: InputError naming the cell); a blocked cell's
  // value is kept when it is >= 1 and read as +inf otherwise (tcod marks
  // obstacles 0), so clearing the cell later never lets in a bad value.
  static std::shared_ptr<const CellCosts> for_grid(const Grid& grid, const float* data, std::int64_t row_stride);

  std::int32_t width() const { return width_; }
  std::int32_t height() const { return height_; }
  // Index as Grid::index; the frame outside the map is +inf.
  const float* padded() const { return padded_.data(); }
  std::size_t padded_size() const { return padded_.size(); }
  float at(std::int32_t x, std::int32_t y) const {
    return padded_[static_cast<std::size_t>(y + 1) * static_cast<std::size_t>(width_ + 2) + (x + 1)];
  }
  bool blocks(std::int32_t x, std::int32_t y) const { return !(at(x, y) < kInf); }
  // The least finite cost stored (1 when none is finite): the heuristics are
  // scaled by it, so A* stays optimal. Taken over every finite value, blocked
  // cells' included, so it stays a lower bound whatever cells are cleared later.
  double least() const { return least_; }

  static constexpr float kInf = std::numeric_limits<float>::infinity();

 private:
  CellCosts() = default;
  std::int32_t width_ = 0, height_ = 0;
  double least_ = 1.0;
  std::vector<float> padded_;
};

}  // namespace mmp
