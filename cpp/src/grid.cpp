#include "mmp/grid.hpp"

#include <algorithm>
#include <atomic>
#include <string>
#include <utility>

#include "mmp/block_abstraction.hpp"
#include "mmp/cell_costs.hpp"
#include "mmp/errors.hpp"
#include "mmp/limits.hpp"

namespace mmp {

void check_map_size(std::int64_t width, std::int64_t height) {
  if (width <= 0 || height <= 0) {
    throw InputError("map size " + std::to_string(width) + " x " + std::to_string(height) + " must be positive");
  }
  if (width > limits::kMaxSide || height > limits::kMaxSide || width * height > limits::kMaxCells) {
    throw InputError("map size " + std::to_string(width) + " x " + std::to_string(height) + " exceeds the limit (" +
                     std::to_string(limits::kMaxSide) + " per side, " + std::to_string(limits::kMaxCells) + " cells)");
  }
}

namespace {
std::uint64_t next_serial() {
  static std::atomic<std::uint64_t> next{1};
  return next.fetch_add(1);
}
}  // namespace

Grid::Grid() : abstractions_(std::make_unique<BlockAbstractionCache>()), serial_(next_serial()) {}

Grid::Grid(const Grid& other)
    : width_(other.width_),
      height_(other.height_),
      cells_(other.cells_),
      abstractions_(std::make_unique<BlockAbstractionCache>()),
      costs_(other.costs_),
      serial_(next_serial()) {}

// The moved-from grid is the empty 0 x 0 map (its cells are gone: keeping
// its size would let in_bounds pass for cells that are not there), with a
// fresh cache, so abstractions() is never null, and a new serial. The cache
// moves with the cells and their write count (it was checked against them).
Grid::Grid(Grid&& other) noexcept
    : width_(std::exchange(other.width_, 0)),
      height_(std::exchange(other.height_, 0)),
      cells_(std::move(other.cells_)),
      abstractions_(std::exchange(other.abstractions_, std::make_unique<BlockAbstractionCache>())),
      costs_(std::move(other.costs_)),
      serial_(std::exchange(other.serial_, next_serial())),
      writes_(std::exchange(other.writes_, 0)),
      view_writes_(other.view_writes_.exchange(0)) {}

Grid& Grid::operator=(const Grid& other) {
  if (this != &other) {
    width_ = other.width_;
    height_ = other.height_;
    cells_ = other.cells_;
    abstractions_ = std::make_unique<BlockAbstractionCache>();
    costs_ = other.costs_;
    serial_ = next_serial();
    ++writes_;
  }
  return *this;
}

Grid& Grid::operator=(Grid&& other) noexcept {
  if (this != &other) {
    width_ = std::exchange(other.width_, 0);
    height_ = std::exchange(other.height_, 0);
    cells_ = std::move(other.cells_);
    other.cells_.clear();
    abstractions_ = std::exchange(other.abstractions_, std::make_unique<BlockAbstractionCache>());
    costs_ = std::move(other.costs_);
    other.costs_.reset();
    serial_ = std::exchange(other.serial_, next_serial());
    writes_ = std::exchange(other.writes_, 0);
    view_writes_.store(other.view_writes_.exchange(0));
  }
  return *this;
}

Grid::~Grid() = default;

Grid::Grid(std::int64_t width, std::int64_t height)
    : abstractions_(std::make_unique<BlockAbstractionCache>()), serial_(next_serial()) {
  check_map_size(width, height);
  width_ = static_cast<std::int32_t>(width);
  height_ = static_cast<std::int32_t>(height);
  // One zero-filling pass (kFree == 0), then only the one-cell frame outside.
  static_assert(kFree == 0, "the grid is zero-filled as free");
  const std::size_t stride = static_cast<std::size_t>(width) + 2;
  cells_.assign(stride * static_cast<std::size_t>(height + 2), kFree);
  std::fill_n(cells_.begin(), stride, kOutside);
  std::fill_n(cells_.end() - static_cast<std::ptrdiff_t>(stride), stride, kOutside);
  for (std::size_t row = 1; row <= static_cast<std::size_t>(height_); ++row) {
    cells_[row * stride] = kOutside;
    cells_[row * stride + stride - 1] = kOutside;
  }
}

Grid Grid::from_mask(const std::uint8_t* data, std::int64_t width, std::int64_t height, std::int64_t row_stride) {
  Grid grid(width, height);
  if (row_stride < width) throw InputError("mask row stride is smaller than its width");
  // Local bounds: the byte stores could alias grid.width_, which would stop
  // the compiler from vectorising the row loop (it reloaded width per cell).
  const std::int32_t w = grid.width_, h = grid.height_;
  for (std::int32_t y = 0; y < h; ++y) {
    const std::uint8_t* row = data + y * row_stride;
    std::uint8_t* out = grid.cells_.data() + grid.index(0, y);
    for (std::int32_t x = 0; x < w; ++x) out[x] = row[x] != 0 ? kBlocked : kFree;
  }
  return grid;
}

void Grid::set_blocked(std::int64_t x, std::int64_t y, bool value) {
  if (!in_bounds(x, y)) return;
  ++writes_;
  cells_[index(static_cast<std::int32_t>(x), static_cast<std::int32_t>(y))] = value ? kBlocked : kFree;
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

void Grid::set_costs(std::shared_ptr<const CellCosts> costs) {
  if (costs && (costs->width() != width_ || costs->height() != height_)) {
    throw InputError("costs are " + std::to_string(costs->width()) + " x " + std::to_string(costs->height()) +
                     ", the map is " + std::to_string(width_) + " x " + std::to_string(height_));
  }
  costs_ = std::move(costs);
}

std::int64_t Grid::blocked_count() const { return std::count(cells_.begin(), cells_.end(), kBlocked); }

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
