#include "mmp/grid.hpp"

#include <algorithm>
#include <string>

#include "mmp/errors.hpp"
#include "mmp/limits.hpp"

namespace mmp {

namespace {
void check_size(std::int64_t width, std::int64_t height) {
  if (width <= 0 || height <= 0) {
    throw InputError("map size " + std::to_string(width) + " x " + std::to_string(height) +
                     " must be positive");
  }
  if (width > limits::kMaxSide || height > limits::kMaxSide ||
      width * height > limits::kMaxCells) {
    throw InputError("map size " + std::to_string(width) + " x " + std::to_string(height) +
                     " exceeds the limit (" + std::to_string(limits::kMaxSide) + " per side, " +
                     std::to_string(limits::kMaxCells) + " cells)");
  }
}
}  // namespace

Grid::Grid(std::int64_t width, std::int64_t height) {
  check_size(width, height);
  width_ = static_cast<std::int32_t>(width);
  height_ = static_cast<std::int32_t>(height);
  cells_.assign(static_cast<std::size_t>(width + 2) * static_cast<std::size_t>(height + 2),
                kOutside);
  for (std::int32_t y = 0; y < height_; ++y) {
    std::fill_n(cells_.begin() + index(0, y), width_, kFree);
  }
}

Grid Grid::from_mask(const std::uint8_t* data, std::int64_t width, std::int64_t height,
                     std::int64_t row_stride) {
  Grid grid(width, height);
  if (row_stride < width) throw InputError("mask row stride is smaller than its width");
  for (std::int32_t y = 0; y < grid.height_; ++y) {
    const std::uint8_t* row = data + y * row_stride;
    std::uint8_t* out = grid.cells_.data() + grid.index(0, y);
    for (std::int32_t x = 0; x < grid.width_; ++x) out[x] = row[x] ? kBlocked : kFree;
  }
  return grid;
}

void Grid::set_blocked(std::int64_t x, std::int64_t y, bool value) {
  if (!in_bounds(x, y)) return;
  cells_[index(static_cast<std::int32_t>(x), static_cast<std::int32_t>(y))] =
      value ? kBlocked : kFree;
}

void Grid::block_border() {
  for (std::int32_t x = 0; x < width_; ++x) {
    set_blocked(x, 0);
    set_blocked(x, height_ - 1);
  }
  for (std::int32_t y = 0; y < height_; ++y) {
    set_blocked(0, y);
    set_blocked(width_ - 1, y);
  }
}

std::int64_t Grid::blocked_count() const {
  return std::count(cells_.begin(), cells_.end(), kBlocked);
}

std::vector<std::uint8_t> Grid::to_mask() const {
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(cell_count()));
  for (std::int32_t y = 0; y < height_; ++y) {
    const std::uint8_t* row = cells_.data() + index(0, y);
    for (std::int32_t x = 0; x < width_; ++x) {
      mask[static_cast<std::size_t>(y) * width_ + x] = row[x] == kBlocked ? 1 : 0;
    }
  }
  return mask;
}

}  // namespace mmp
