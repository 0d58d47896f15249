#pragma once
// The per-cell memory a Searcher keeps between queries and the process-wide
// cache that hands it on to the next Searcher of the same map shape
// (pool_cache.cpp; set_pool_cache_limit in mmp/search.hpp bounds it).
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>

namespace mmp {

// The per-cell memory of searches on one map shape, and what reusing it
// needs: the query epoch and the boxes marked since the last clear.
struct SearchPools {
  struct Free {
    void operator()(void* pool) const noexcept { std::free(pool); }
  };
  // Padded bounding box (inclusive) of the status bytes one query may have marked.
  struct DirtyBox {
    std::int32_t x0, y0, x1, y1;
  };
  // status[i] = (epoch << 5) | (parent direction << 2) | state. A byte of an
  // earlier epoch is below (epoch << 5), so "fresh" is one comparison.
  std::unique_ptr<std::uint8_t[], Free> status;
  // g per cell, as double or int32 (raw storage for 8 bytes a cell); valid
  // only where status says generated this epoch.
  std::unique_ptr<unsigned char[], Free> g;
  std::size_t cells = 0;    // padded cells of the shape they were made for
  std::int32_t stride = 0;  // its row stride: the boxes are in its coordinates
  std::uint32_t epoch = 0;  // of the last query, 0..7
  // One box per query since the last clear, cleared box by box when the
  // epoch wraps, so many small queries on a big map clear little.
  std::array<DirtyBox, 7> dirty{};
  std::size_t dirty_count = 0;

  std::size_t bytes() const { return cells * (1 + sizeof(double)); }
};

// The most recent pools made for a padded shape (cells, stride), or null;
// and the pools a Searcher gives back when it ends (kept within the limit).
std::unique_ptr<SearchPools> take_pools(std::size_t cells, std::int32_t stride);
void give_pools(std::unique_ptr<SearchPools> pools);

}  // namespace mmp
