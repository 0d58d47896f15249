#include "mmp/block_abstraction.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <fstream>
#include <string>
#include <utility>

#include <sys/resource.h>
#include <unistd.h>

#include "mmp/errors.hpp"

namespace mmp {

namespace {

// The forward half of the moves (east, south, south-east, south-west): each
// undirected move of the grid is one (a, a + move) pair of one entry.
struct Move {
  std::int32_t dx, dy;
};
constexpr Move kForward[4] = {{1, 0}, {0, 1}, {1, 1}, {-1, 1}};

std::size_t move_count(Diagonal d) { return d == Diagonal::Never ? 2 : 4; }

// One crossing of a block border: the cells (x_lo, y_lo) of node lo and
// (x_hi, y_hi) of node hi, lo < hi, and the smaller gap of the two.
struct Crossing {
  std::int32_t lo, hi, x_lo, y_lo, x_hi, y_hi;
  std::int32_t gap;
};

}  // namespace

BlockAbstraction::BlockAbstraction(const Grid& grid, const BlockAbstractionParams& params, const CellCosts* costs)
    : params_(params), costs_key_(costs) {
  if (params.block < 1) {
    throw InputError("block abstraction: block must be a positive integer, got " + std::to_string(params.block));
  }
  if (params.rep_clearance < 0 || params.rep_clearance > kMaxRepClearance) {
    throw InputError("block abstraction: rep_clearance must be in 0.." + std::to_string(kMaxRepClearance) + ", got " +
                     std::to_string(params.rep_clearance));
  }
  width_ = grid.width();
  height_ = grid.height();
  if (width_ <= 0 || height_ <= 0) throw InputError("block abstraction: the grid is empty");
  if (costs != nullptr && (costs->width() != width_ || costs->height() != height_)) {
    throw InputError("block abstraction: costs are " + std::to_string(costs->width()) + " x " +
                     std::to_string(costs->height()) + ", the map " + std::to_string(width_) + " x " +
                     std::to_string(height_));
  }
  // With costs, the cells' codes with every cell they block made a wall:
  // the same layout (both padded as Grid::index), so the passes below read either.
  std::vector<std::uint8_t> codes;
  const std::uint8_t* cells = grid.padded();
  if (costs != nullptr) {
    codes.assign(grid.padded(), grid.padded() + grid.padded_size());
    const float* c = costs->padded();
    for (std::size_t i = 0; i < codes.size(); ++i) {
      if (codes[i] == kFree && !(c[i] < CellCosts::kInf)) codes[i] = kBlocked;
    }
    cells = codes.data();
  }
  // A block larger than the map is one block: the same nodes as block = the longer side.
  const std::int32_t block = static_cast<std::int32_t>(std::min<std::int64_t>(params.block, std::max(width_, height_)));
  gap_cap_ = static_cast<std::int32_t>(std::max<std::int64_t>(params.rep_clearance, 1));
  label_cells(cells, block);
  gap_cells(cells);
  find_edges(cells, block);
  codes = {};
  build_adjacency();
  find_reps(block);
  labels_ = BlockLabels::from_padded(width_, height_, std::move(label_), node_count_);
  label_ = {};
}

// Union-find over each free cell's backward moves (west, north-west, north,
// north-east) that stay inside its block, every root the smallest cell index
// of its set (a larger root is linked under a smaller one), in label_ itself
// (padded cell indices). Then one row-major pass gives each root (its
// component's first cell) the next id and every other cell its parent's id:
// a parent's index is smaller, so its id is already final.
void BlockAbstraction::label_cells(const std::uint8_t* cells, std::int32_t block) {
  const std::int64_t stride = std::int64_t{width_} + 2;
  label_.assign(static_cast<std::size_t>(stride) * (static_cast<std::size_t>(height_) + 2), -1);
  std::int32_t* par = label_.data();
  const Diagonal diag = params_.diagonal;
  auto find = [par](std::int32_t i) {
    while (par[i] != i) {
      par[i] = par[par[i]];  // path halving: parents only get smaller
      i = par[i];
    }
    return i;
  };
  auto unite = [&](std::int32_t a, std::int32_t b) {
    a = find(a);
    b = find(b);
    if (a < b) {
      par[b] = a;
    } else if (b < a) {
      par[a] = b;
    }
  };
  const std::int32_t n_stride = static_cast<std::int32_t>(stride);
  for (std::int32_t y = 0, in_y = 0; y < height_; ++y, in_y = in_y + 1 == block ? 0 : in_y + 1) {
    const bool top = in_y == 0;  // no north move inside the block
    const std::int32_t row = static_cast<std::int32_t>(index(0, y));
    for (std::int32_t x = 0, in_x = 0; x < width_; ++x, in_x = in_x + 1 == block ? 0 : in_x + 1) {
      const std::int32_t i = row + x;
      if (cells[i] != kFree) continue;
      ++cells_labelled_;
      par[i] = i;
      const bool left = in_x == 0, right = in_x == block - 1;  // x + 1 off the map is the frame: not free
      const bool w_free = !left && cells[i - 1] == kFree, n_free = !top && cells[i - n_stride] == kFree;
      if (w_free) unite(i, i - 1);
      if (n_free) unite(i, i - n_stride);
      if (top || diag == Diagonal::Never) continue;
      if (!left && cells[i - n_stride - 1] == kFree && (diag == Diagonal::Always || (w_free && n_free))) {
        unite(i, i - n_stride - 1);
      }
      if (!right && cells[i - n_stride + 1] == kFree &&
          (diag == Diagonal::Always || (n_free && cells[i + 1] == kFree))) {
        unite(i, i - n_stride + 1);
      }
    }
  }
  const std::int32_t rows_of_blocks = (height_ + block - 1) / block;
  row_first_node_.assign(static_cast<std::size_t>(rows_of_blocks) + 1, 0);
  std::int32_t next = 0;
  for (std::int32_t y = 0; y < height_; ++y) {
    if (y % block == 0) row_first_node_[static_cast<std::size_t>(y / block)] = next;
    std::int32_t* row = par + index(0, y);
    const std::int32_t first = static_cast<std::int32_t>(index(0, y));
    for (std::int32_t x = 0; x < width_; ++x) {
      if (row[x] < 0) continue;
      row[x] = row[x] == first + x ? next++ : par[row[x]];
    }
  }
  row_first_node_.back() = next;
  node_count_ = next;
}

// Chebyshev distance to the nearest wall (map edge included), by rows then
// columns, each capped at gap_cap + 1: gap = min(cap, distance - 1).
void BlockAbstraction::gap_cells(const std::uint8_t* cells) {
  const std::int32_t w = width_, h = height_, far = gap_cap_ + 1;
  std::vector<std::uint8_t> row_dist(static_cast<std::size_t>(w) * h);
  for (std::int32_t y = 0; y < h; ++y) {
    std::uint8_t* out = row_dist.data() + static_cast<std::size_t>(y) * w;
    const std::uint8_t* in = cells + index(0, y);
    std::int32_t d = 0;  // the map edge left of x = 0 is a wall
    for (std::int32_t x = 0; x < w; ++x) {
      d = in[x] != kFree ? 0 : std::min(d + 1, far);
      out[x] = static_cast<std::uint8_t>(d);
    }
    d = 0;  // and the edge right of x = w - 1
    for (std::int32_t x = w - 1; x >= 0; --x) {
      d = out[x] == 0 ? 0 : std::min(d + 1, far);
      out[x] = static_cast<std::uint8_t>(std::min<std::int32_t>(out[x], d));
    }
  }
  gap_.assign(static_cast<std::size_t>(w) * h, 0);
  for (std::int32_t y = 0; y < h; ++y) {
    const std::uint8_t* mid = row_dist.data() + static_cast<std::size_t>(y) * w;
    std::int8_t* out = gap_.data() + static_cast<std::size_t>(y) * w;
    for (std::int32_t x = 0; x < w; ++x) {
      std::int32_t best = mid[x];
      for (std::int32_t k = 1; k < best; ++k) {
        // Rows y - k and y + k: a row outside the map is a wall row.
        const std::int32_t up = y - k < 0 ? 0 : mid[x - static_cast<std::ptrdiff_t>(k) * w];
        const std::int32_t down = y + k >= h ? 0 : mid[x + static_cast<std::ptrdiff_t>(k) * w];
        best = std::min(best, std::max(k, std::min(up, down)));
      }
      out[x] = static_cast<std::int8_t>(best == 0 ? -1 : std::min<std::int32_t>(gap_cap_, best - 1));
    }
  }
}

// The crossings of each block row (those whose upper cell lies in it), one
// edge per (lo, hi) with its portal. Every crossing of one edge starts in one
// block row and the node ids of a block row are consecutive, so the edges
// come out sorted by (lo, hi).
void BlockAbstraction::find_edges(const std::uint8_t* cells, std::int32_t block) {
  const std::int32_t w = width_, h = height_;
  const bool ncc = params_.diagonal == Diagonal::NoCornerCut;
  const std::size_t moves = move_count(params_.diagonal);
  const std::int64_t stride = std::int64_t{w} + 2;
  std::vector<Crossing> cross;
  // The moves from cell (x, y) of this block row: only those leaving the
  // block can join two nodes (inside a block a legal move joins one
  // component), and the frame of outside cells ends the moves off the map.
  auto scan = [&](std::int32_t x, std::int32_t y) {
    const std::int64_t a = index(x, y);
    if (cells[a] != kFree) return;
    for (std::size_t m = 0; m < moves; ++m) {
      const std::int32_t dx = kForward[m].dx, dy = kForward[m].dy;
      const std::int64_t b = a + dx + dy * stride;
      if (cells[b] != kFree) continue;
      const std::int32_t la = label_[static_cast<std::size_t>(a)], lb = label_[static_cast<std::size_t>(b)];
      if (la == lb) continue;
      if (dx != 0 && dy != 0 && ncc && (cells[a + dx] != kFree || cells[a + dy * stride] != kFree)) continue;
      const std::int32_t g =
          std::min(gap_[static_cast<std::size_t>(y) * w + x], gap_[static_cast<std::size_t>(y + dy) * w + x + dx]);
      if (la < lb) {
        cross.push_back({la, lb, x, y, x + dx, y + dy, g});
      } else {
        cross.push_back({lb, la, x + dx, y + dy, x, y, g});
      }
    }
  };
  for (std::int32_t y0 = 0; y0 < h; y0 += block) {
    const std::int32_t y1 = std::min(h, y0 + block);
    cross.clear();
    for (std::int32_t y = y0; y < y1 - 1; ++y) {
      // Above the block row's last row only the block columns' borders
      // (x = k block - 1 and k block; disjoint for block >= 2) have such moves.
      for (std::int32_t x = block - 1; x < w; x += block) {
        scan(x, y);
        if (x + 1 < w) scan(x + 1, y);
      }
    }
    for (std::int32_t x = 0; x < w; ++x) scan(x, y1 - 1);
    std::sort(cross.begin(), cross.end(),
              [](const Crossing& p, const Crossing& q) { return p.lo != q.lo ? p.lo < q.lo : p.hi < q.hi; });
    for (std::size_t i = 0; i < cross.size();) {
      std::size_t j = i;
      std::int64_t sx = 0, sy = 0;  // sums of x_lo + x_hi, y_lo + y_hi (twice the midpoints)
      while (j < cross.size() && cross[j].lo == cross[i].lo && cross[j].hi == cross[i].hi) {
        sx += cross[j].x_lo + cross[j].x_hi;
        sy += cross[j].y_lo + cross[j].y_hi;
        ++j;
      }
      // The oracle's mean: the sum of the exact half-integer midpoints, divided once.
      const double cnt = static_cast<double>(j - i);
      const double cmx = (static_cast<double>(sx) / 2.0) / cnt, cmy = (static_cast<double>(sy) / 2.0) / cnt;
      auto off = [&](const Crossing& c) {
        const double ex = (c.x_lo + c.x_hi) / 2.0 - cmx, ey = (c.y_lo + c.y_hi) / 2.0 - cmy;
        const double ex2 = ex * ex, ey2 = ey * ey;  // two roundings, then a third: no fused multiply-add
        return ex2 + ey2;
      };
      std::size_t best = i;
      double best_off = off(cross[i]);
      for (std::size_t k = i + 1; k < j; ++k) {
        const Crossing& c = cross[k];
        const Crossing& b = cross[best];
        const double o = off(c);
        const bool better =
            c.gap != b.gap
                ? c.gap > b.gap
                : (o != best_off ? o < best_off
                                 : std::tie(c.y_hi, c.x_hi, c.y_lo, c.x_lo) < std::tie(b.y_hi, b.x_hi, b.y_lo, b.x_lo));
        if (better) {
          best = k;
          best_off = o;
        }
      }
      const Crossing& c = cross[best];
      edge_lo_.push_back(c.lo);
      edge_hi_.push_back(c.hi);
      portals_.insert(portals_.end(), {c.x_lo, c.y_lo, c.x_hi, c.y_hi});
      i = j;
    }
  }
  edge_lo_.shrink_to_fit();
  edge_hi_.shrink_to_fit();
  portals_.shrink_to_fit();
}

void BlockAbstraction::build_adjacency() {
  const std::size_t n = static_cast<std::size_t>(node_count_);
  adj_offsets_.assign(n + 1, 0);
  for (std::size_t e = 0; e < edge_lo_.size(); ++e) {
    ++adj_offsets_[static_cast<std::size_t>(edge_lo_[e]) + 1];
    ++adj_offsets_[static_cast<std::size_t>(edge_hi_[e]) + 1];
  }
  for (std::size_t u = 0; u < n; ++u) adj_offsets_[u + 1] += adj_offsets_[u];
  adj_targets_.assign(edge_lo_.size() * 2, 0);
  std::vector<std::int64_t> fill(adj_offsets_.begin(), adj_offsets_.end() - 1);
  for (std::size_t e = 0; e < edge_lo_.size(); ++e) {
    adj_targets_[static_cast<std::size_t>(fill[static_cast<std::size_t>(edge_lo_[e])]++)] = edge_hi_[e];
    adj_targets_[static_cast<std::size_t>(fill[static_cast<std::size_t>(edge_hi_[e])]++)] = edge_lo_[e];
  }
  for (std::size_t u = 0; u < n; ++u) {
    std::sort(adj_targets_.begin() + adj_offsets_[u], adj_targets_.begin() + adj_offsets_[u + 1]);
  }
}

// Per block row (whose node ids are consecutive): centroids, then the best
// cell of each node in one row-major pass (ties go to the first cell met,
// i.e. the smaller y, then the smaller x).
void BlockAbstraction::find_reps(std::int32_t block) {
  const std::int32_t w = width_, h = height_;
  const std::int32_t clear = static_cast<std::int32_t>(params_.rep_clearance);
  reps_.assign(static_cast<std::size_t>(node_count_) * 2, 0);
  std::vector<std::int64_t> sx, sy, cnt;
  std::vector<std::int32_t> best_gap;
  std::vector<double> best_d2, cx, cy;
  const std::size_t stride = static_cast<std::size_t>(w) + 2;
  for (std::int32_t y0 = 0, r = 0; y0 < h; y0 += block, ++r) {
    const std::int32_t y1 = std::min(h, y0 + block);
    const std::int32_t first = row_first_node_[static_cast<std::size_t>(r)];
    const std::size_t k = static_cast<std::size_t>(row_first_node_[static_cast<std::size_t>(r) + 1] - first);
    sx.assign(k, 0);
    sy.assign(k, 0);
    cnt.assign(k, 0);
    best_gap.assign(k, -1);
    best_d2.assign(k, 0.0);
    for (std::int32_t y = y0; y < y1; ++y) {
      const std::int32_t* row = label_.data() + static_cast<std::size_t>(y + 1) * stride + 1;
      for (std::int32_t x = 0; x < w; ++x) {
        if (row[x] < 0) continue;
        const std::size_t u = static_cast<std::size_t>(row[x] - first);
        sx[u] += x;
        sy[u] += y;
        ++cnt[u];
      }
    }
    // The centroids, each divided once (as the oracle's bincount means).
    cx.resize(k);
    cy.resize(k);
    for (std::size_t u = 0; u < k; ++u) {
      cx[u] = static_cast<double>(sx[u]) / static_cast<double>(cnt[u]);
      cy[u] = static_cast<double>(sy[u]) / static_cast<double>(cnt[u]);
    }
    for (std::int32_t y = y0; y < y1; ++y) {
      const std::int32_t* row = label_.data() + static_cast<std::size_t>(y + 1) * stride + 1;
      for (std::int32_t x = 0; x < w; ++x) {
        if (row[x] < 0) continue;
        const std::size_t u = static_cast<std::size_t>(row[x] - first);
        const double ex = x - cx[u], ey = y - cy[u];
        const double ex2 = ex * ex, ey2 = ey * ey;
        const double d2 = ex2 + ey2;
        const std::int32_t g = std::min<std::int32_t>(gap_[static_cast<std::size_t>(y) * w + x], clear);
        if (g > best_gap[u] || (g == best_gap[u] && d2 < best_d2[u])) {
          best_gap[u] = g;
          best_d2[u] = d2;
          reps_[(first + u) * 2] = x;
          reps_[(first + u) * 2 + 1] = y;
        }
      }
    }
  }
  row_first_node_ = {};
}

std::int64_t BlockAbstraction::find_edge(std::int64_t lo, std::int64_t hi) const {
  const auto key = std::make_pair(lo, hi);
  std::size_t a = 0, b = edge_lo_.size();
  while (a < b) {
    const std::size_t mid = a + (b - a) / 2;
    if (std::make_pair(std::int64_t{edge_lo_[mid]}, std::int64_t{edge_hi_[mid]}) < key) {
      a = mid + 1;
    } else {
      b = mid;
    }
  }
  if (a < edge_lo_.size() && edge_lo_[a] == lo && edge_hi_[a] == hi) return static_cast<std::int64_t>(a);
  return -1;
}

bool BlockAbstraction::matches(const Grid& grid, const CellCosts* costs) const {
  if (grid.width() != width_ || grid.height() != height_) return false;
  const std::uint8_t* cells = grid.padded();
  const std::int32_t* labels = labels_->padded();
  const std::size_t size = labels_->padded_size();
  if (grid.padded_size() != size) return false;
  bool same = true;
  if (costs == nullptr) {
    for (std::size_t i = 0; i < size; ++i) same &= (cells[i] != kFree) == (labels[i] < 0);
    return same;
  }
  if (costs->padded_size() != size) return false;
  const float* c = costs->padded();
  for (std::size_t i = 0; i < size; ++i) same &= (cells[i] != kFree || !(c[i] < CellCosts::kInf)) == (labels[i] < 0);
  return same;
}

void NodeScratch::begin(std::size_t n) {
  if (mark.size() < n) {
    mark.assign(n, 0);
    g.resize(n);
    parent.resize(n);
    epoch = 0;
  }
  if (epoch > UINT32_MAX - 4) {  // wrapped: no old mark may equal a new epoch
    std::fill(mark.begin(), mark.end(), 0U);
    epoch = 0;
  }
  epoch += 2;
}

BlockAbstraction::ScratchLease::~ScratchLease() {
  std::lock_guard<std::mutex> lock(owner_.scratch_mutex_);
  owner_.scratch_pool_.push_back(std::move(scratch_));
}

BlockAbstraction::ScratchLease BlockAbstraction::scratch() const {
  std::unique_ptr<NodeScratch> s;
  {
    std::lock_guard<std::mutex> lock(scratch_mutex_);
    if (!scratch_pool_.empty()) {
      s = std::move(scratch_pool_.back());
      scratch_pool_.pop_back();
    }
  }
  if (!s) s = std::make_unique<NodeScratch>();
  return ScratchLease(*this, std::move(s));
}

std::size_t BlockAbstraction::held_bytes() const {
  return labels_->padded_size() * sizeof(std::int32_t) + gap_.size() +
         (edge_lo_.size() + edge_hi_.size() + portals_.size() + adj_targets_.size() + reps_.size()) *
             sizeof(std::int32_t) +
         adj_offsets_.size() * sizeof(std::int64_t);
}

std::int64_t abstraction_bytes(std::int64_t width, std::int64_t height, std::int64_t block) {
  const double cells =
      static_cast<double>(std::max<std::int64_t>(width, 0)) * static_cast<double>(std::max<std::int64_t>(height, 0));
  const double side = static_cast<double>(std::max<std::int64_t>(block, 1));
  const double bytes = cells * (static_cast<double>(kAbstractionCellBytes) +
                                static_cast<double>(kAbstractionBlockBytes) / (side * side));
  return static_cast<std::int64_t>(std::ceil(bytes));
}

std::int64_t available_memory() {
  std::int64_t out = -1;
  {
    std::ifstream in("/proc/meminfo");
    std::string key, unit;
    std::int64_t kib = 0;
    while (in >> key >> kib >> unit) {
      if (key == "MemAvailable:") {
        out = kib * 1024;
        break;
      }
    }
  }
  // A process under an address-space limit (ulimit -v) has only what is left below it.
  struct rlimit limit {};
  if (getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
    std::ifstream statm("/proc/self/statm");
    std::int64_t pages = 0;
    if (statm >> pages) {
      const std::int64_t used = pages * static_cast<std::int64_t>(sysconf(_SC_PAGESIZE));
      const std::int64_t left = std::max<std::int64_t>(static_cast<std::int64_t>(limit.rlim_cur) - used, 0);
      out = out < 0 ? left : std::min(out, left);
    }
  }
  return out;
}

void check_abstraction_memory(std::int64_t width, std::int64_t height, std::int64_t block, std::int64_t limit) {
  const std::int64_t need = abstraction_bytes(width, height, block);
  if (limit < 0 || need <= limit) return;
  const auto size = [](std::int64_t b) {
    char buf[32];
    const double v = static_cast<double>(b);
    std::snprintf(buf, sizeof buf, v >= 1073741824.0 ? "%.1f GiB" : "%.1f MiB",
                  v >= 1073741824.0 ? v / 1073741824.0 : v / 1048576.0);
    return std::string(buf);
  };
  const double per_cell = static_cast<double>(need) / (static_cast<double>(width) * static_cast<double>(height));
  char rate[32];
  std::snprintf(rate, sizeof rate, "%.0f", per_cell);
  throw InputError("the block abstraction needs about " + size(need) + " for this " + std::to_string(width) + " x " +
                   std::to_string(height) + " map in blocks of " + std::to_string(block) + " (" + rate +
                   " bytes a cell), more than the " + size(limit) + " available");
}

BlockAbstractionCache::Key BlockAbstractionCache::key_of(const BlockAbstractionParams& p, const CellCosts* costs) {
  return std::make_tuple(p.block, static_cast<int>(p.diagonal), p.rep_clearance, costs);
}

std::shared_ptr<const BlockAbstraction> BlockAbstractionCache::get(const Grid& grid,
                                                                   const BlockAbstractionParams& params,
                                                                   const std::shared_ptr<const CellCosts>& costs) {
  std::shared_ptr<Slot> slot;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& s = slots_[key_of(params, costs.get())];
    if (!s) s = std::make_shared<Slot>();
    slot = s;
  }
  std::lock_guard<std::mutex> build(slot->build);
  // Views first, then the count: a view closing bumps the count before it
  // stops being open, so a get that sees none open sees its writes counted.
  const bool counted = grid.open_views() == 0;
  const std::uint64_t writes = grid.write_count();
  if (slot->value && counted && slot->checked_at == writes) return slot->value;  // unwritten since
  if (!slot->value || !slot->value->matches(grid, costs.get())) {
    slot->value.reset();  // the old one (if any) is freed before the new one is built
    slot->value = std::make_shared<const BlockAbstraction>(grid, params, costs.get());
    slot->costs = costs;
  }
  slot->checked_at = writes;
  return slot->value;
}

std::size_t BlockAbstractionCache::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::size_t n = 0;
  for (const auto& kv : slots_) {
    std::lock_guard<std::mutex> build(kv.second->build);
    n += kv.second->value ? 1 : 0;
  }
  return n;
}

bool BlockAbstractionCache::holds(const BlockAbstractionParams& p, const CellCosts* costs) const {
  std::shared_ptr<Slot> slot;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = slots_.find(key_of(p, costs));
    if (it == slots_.end()) return false;
    slot = it->second;
  }
  std::lock_guard<std::mutex> build(slot->build);
  return slot->value != nullptr;
}

bool BlockAbstractionCache::release(const BlockAbstraction& which) {
  const BlockAbstractionParams& p = which.params();
  std::shared_ptr<Slot> slot;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = slots_.find(key_of(p, which.costs_key()));
    if (it == slots_.end()) return false;
    slot = it->second;
  }
  std::shared_ptr<const BlockAbstraction> dropped;  // freed outside the locks
  std::shared_ptr<const CellCosts> costs;
  std::lock_guard<std::mutex> build(slot->build);
  if (slot->value.get() != &which) return false;
  dropped = std::move(slot->value);
  costs = std::move(slot->costs);
  return true;
}

std::shared_ptr<const BlockAbstraction> block_abstraction_of(const Grid& grid, const BlockAbstractionParams& params,
                                                             const std::shared_ptr<const CellCosts>& costs) {
  return grid.abstractions().get(grid, params, costs);
}

}  // namespace mmp
