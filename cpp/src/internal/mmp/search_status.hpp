#pragma once
// The status byte a query keeps per padded cell, and the box of cells it
// marked (search.cpp, search_run.cpp; the pools in search_pools.hpp).
#include <algorithm>
#include <cstdint>
#include <limits>

#include "mmp/grid.hpp"
#include "mmp/search_pools.hpp"

namespace mmp::search_detail {

enum State : std::uint32_t { kGenerated = 1, kOpen = 2, kClosed = 3 };

// The status byte of a cell for one query: (epoch << 5) | (parent direction
// << 2) | state. A byte of an earlier epoch is below `base`, so it reads as
// state 0 (not generated yet) without any clearing.
struct StatusCodes {
  std::uint32_t base;  // epoch << 5
  std::uint32_t state(std::uint8_t s) const { return s >= base ? (s & 3u) : 0u; }
  std::uint8_t mark(std::uint32_t st, int parent_dir) const {
    return static_cast<std::uint8_t>(base | (static_cast<std::uint32_t>(parent_dir) << 2) | st);
  }
};

// Bounding box of the start and every scanned cell: each cell a query marks
// is within one row and one column of it. Recorded on every exit,
// exceptions included, so the next clear finds every mark.
struct TouchedBox {
  SearchPools& pools;
  std::int64_t x0 = std::numeric_limits<std::int64_t>::max(), y0 = x0, x1 = -1, y1 = -1;
  void add(std::int64_t x, std::int64_t y) {
    x0 = std::min(x0, x);
    y0 = std::min(y0, y);
    x1 = std::max(x1, x);
    y1 = std::max(y1, y);
  }
  ~TouchedBox() {
    if (x1 < 0) return;
    // Padded coordinates are x + 1, y + 1; one more each way for the
    // neighbours. That stays inside the padded grid.
    pools.dirty[pools.dirty_count++] =
        SearchPools::DirtyBox{static_cast<std::int32_t>(x0), static_cast<std::int32_t>(y0),
                              static_cast<std::int32_t>(x1 + 2), static_cast<std::int32_t>(y1 + 2)};
  }
};

// The map cell of a padded index.
inline Cell cell_at(std::uint32_t idx, std::int32_t stride) {
  return Cell(static_cast<std::int32_t>(idx % stride) - 1, static_cast<std::int32_t>(idx / stride) - 1);
}

}  // namespace mmp::search_detail
