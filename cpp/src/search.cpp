#include "mmp/search.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iterator>
#include <limits>
#include <mutex>
#include <new>
#include <queue>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>

#include "mmp/errors.hpp"
#include "mmp/limits.hpp"
#include "mmp/message_text.hpp"
#include "mmp/search_pools.hpp"

namespace mmp {

namespace {

constexpr double kSqrt2 = 1.4142135623730951;  // == std::sqrt(2.0), == Python's math.hypot(1, 1)

// Distance metrics over integer offsets. dx*dx + dy*dy is exact in double for
// any map we accept, so sqrt gives the correctly rounded Euclidean distance
// (the same value as Python's math.hypot on these inputs).
struct Euclidean {
  static double dist(std::int64_t dx, std::int64_t dy) { return std::sqrt(static_cast<double>(dx * dx + dy * dy)); }
};
struct Octile {
  static double dist(std::int64_t dx, std::int64_t dy) {
    const double a = static_cast<double>(std::llabs(dx)), b = static_cast<double>(std::llabs(dy));
    return std::max(a, b) + (kSqrt2 - 1.0) * std::min(a, b);
  }
};
struct Manhattan {
  static double dist(std::int64_t dx, std::int64_t dy) { return static_cast<double>(std::llabs(dx) + std::llabs(dy)); }
};

// Neighbour order of the reference implementation.
constexpr int kDx[8] = {-1, -1, 0, 1, 1, 1, 0, -1};
constexpr int kDy[8] = {0, 1, 1, 1, 0, -1, -1, -1};
constexpr int kCardinal[4] = {0, 2, 4, 6};

// OPEN entries: (f, tie, cell) in 16 bytes, compared as unsigned integers: a non-negative
// double's bit pattern orders like its value (f and g are never negative,
// never -0.0, never NaN).
//  - reference mode: tie = order = x * H + y, so f ties go to smaller x,
//    then smaller y (docs/design.md section 5);
//  - prefer_larger_g: tie = ~float(g) bits, so f ties go to the
//    larger g, compared in single precision (rounding is monotone, so a
//    larger g never loses; g values within float precision of each other
//    tie), then to the smaller padded index (smaller y, then smaller x).
//    A 64-bit g would make the entry 24 bytes and its three-part compare
//    branchy; this is a tie-breaking rule beyond reference mode, which needs
//    no particular order among equal keys.
inline std::uint64_t key_bits(double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  return bits;
}
inline std::uint32_t deeper_first(double g) {
  const float gf = static_cast<float>(g);
  std::uint32_t bits;
  std::memcpy(&bits, &gf, sizeof bits);
  return ~bits;
}

#if defined(__SIZEOF_INT128__)
// Each entry is one 128-bit integer, f << 64 | tie << 32 | cell. As a
// scalar, GCC compiles the heap's choice between two children to conditional
// moves (a branch there mispredicts about half the time) and keeps entries
// in registers; as a struct it branched, and spilled and reloaded the moved
// entry through a store-forwarding stall on every pop. The price: on heaps
// far larger than the caches, a branch let the CPU run ahead into the next
// level; measured in docs/benchmarks.md.
__extension__ using Key128 = unsigned __int128;
inline Key128 pack(std::uint64_t f, std::uint32_t tie, std::uint32_t cell) {
  return Key128{f} << 64 | Key128{tie} << 32 | cell;
}
inline std::uint32_t key_tie(Key128 k) { return static_cast<std::uint32_t>(k >> 32); }
inline std::uint32_t key_cell(Key128 k) { return static_cast<std::uint32_t>(k); }
inline bool key_before(Key128 a, Key128 b) { return a < b; }
#else
struct Key128 {
  std::uint64_t f;
  std::uint64_t tie_cell;  // tie << 32 | cell
};
inline Key128 pack(std::uint64_t f, std::uint32_t tie, std::uint32_t cell) {
  return Key128{f, std::uint64_t{tie} << 32 | cell};
}
inline std::uint32_t key_tie(Key128 k) { return static_cast<std::uint32_t>(k.tie_cell >> 32); }
inline std::uint32_t key_cell(Key128 k) { return static_cast<std::uint32_t>(k.tie_cell); }
inline bool key_before(Key128 a, Key128 b) { return (a.f < b.f) | ((a.f == b.f) & (a.tie_cell < b.tie_cell)); }
#endif
// One entry type for both rules: tie = order (reference) or deeper_first(g).
using Entry = Key128;

// The core's std::priority_queue (the design's choice, docs/design.md section 2), with access to its container for
// re-keying every entry in O(n) when the target switches. `key_before` is a total
// order on distinct cells, and equal keys can only be two entries of one
// cell, which are interchangeable, so the pop sequence is that of any exact
// priority queue (the reference's heapq included) and of eager re-keying.
template <class E>
struct Later {
  bool operator()(const E& a, const E& b) const { return key_before(b, a); }
};

template <class E>
class OpenList : public std::priority_queue<E, std::vector<E>, Later<E>> {
 public:
  std::vector<E>& entries() { return this->c; }
  void reheap() { std::make_heap(this->c.begin(), this->c.end(), this->comp); }
};

enum State : std::uint32_t { kGenerated = 1, kOpen = 2, kClosed = 3 };

}  // namespace

std::vector<double> waypoint_weights(Decay decay, double alpha, const std::vector<Cell>& targets) {
  const std::size_t n = targets.size() < 2 ? 0 : targets.size() - 2;
  std::vector<double> legs;  // legs[i] = |t_i t_i+1|
  double total = 0.0;
  for (std::size_t i = 0; i + 1 < targets.size(); ++i) {
    legs.push_back(Euclidean::dist(targets[i + 1].x() - targets[i].x(), targets[i + 1].y() - targets[i].y()));
    total += legs.back();
  }
  std::vector<double> out(n + 1);
  double passed = 0.0;
  for (std::size_t k = 0; k <= n; ++k) {
    if (k > 0) passed += legs[k - 1];
    double e = static_cast<double>(k);  // PerSwitch: the exponent std::pow always got
    if (decay == Decay::Normalised || (decay == Decay::Progress && !(total > 0.0))) {
      e = n == 0 ? 0.0 : static_cast<double>(k) / static_cast<double>(n);
    } else if (decay == Decay::Progress) {
      e = passed / total;
    }
    out[k] = std::pow(alpha, e);
  }
  return out;
}

Searcher::Searcher(const Grid& grid)
    : grid_(grid), grid_cells_(grid.padded()), grid_width_(grid.width()), grid_height_(grid.height()) {}

Searcher::~Searcher() { give_pools(std::move(pools_)); }

namespace {
// The costs a search reads: its options' own, else the grid's (null: none).
const CellCosts* active_costs(const Grid& grid, const SearchOptions& options) {
  return options.costs ? options.costs.get() : grid.costs().get();
}
}  // namespace

void check_search_input(const Grid& grid, const Cell& start, const Cell& goal, const std::vector<Cell>& waypoints,
                        const SearchOptions& options) {
  const auto where = [](const Cell& c) {
    return "(" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ")";
  };
  const std::string size = std::to_string(grid.width()) + " x " + std::to_string(grid.height());
  if (grid.cell_count() == 0) throw InputError("the map is empty");
  if (!grid.in_bounds(start)) throw InputError("start " + where(start) + " is outside the " + size + " map");
  if (!grid.in_bounds(goal)) throw InputError("goal " + where(goal) + " is outside the " + size + " map");
  if (grid.blocked(start)) throw InputError("start " + where(start) + " is on a blocked cell");
  if (grid.blocked(goal)) throw InputError("goal " + where(goal) + " is on a blocked cell");
  if (const CellCosts* costs = active_costs(grid, options)) {
    if (costs->width() != grid.width() || costs->height() != grid.height()) {
      throw InputError("costs are " + std::to_string(costs->width()) + " x " + std::to_string(costs->height()) +
                       ", the map is " + size);
    }
    // The published LLM-A* steps cost their length only: its counts have no meaning with costs.
    if (options.compat != Compat::Off)
      throw InputError("compat llm-astar takes no costs (its moves cost their length)");
    if (costs->blocks(start.x(), start.y())) throw InputError("start " + where(start) + " costs inf (blocked)");
    if (costs->blocks(goal.x(), goal.y())) throw InputError("goal " + where(goal) + " costs inf (blocked)");
  }
  if (!(options.alpha > 0.0 && options.alpha <= 1.0)) {
    throw InputError("alpha " + text::format_value(options.alpha) + " is outside (0, 1]");
  }
  if (!(options.weight >= 1.0) || !std::isfinite(options.weight)) {
    throw InputError("heuristic weight " + text::format_value(options.weight) + " must be a finite number >= 1");
  }
  if (options.max_operations < 0) {
    throw InputError("max_operations " + std::to_string(options.max_operations) + " must be >= 0 (0: no bound)");
  }
  if (!(options.time_limit >= 0.0) || !std::isfinite(options.time_limit)) {
    throw InputError("time_limit " + std::to_string(options.time_limit) +
                     " must be a finite number of seconds >= 0 (0: no bound)");
  }
  if (static_cast<std::int64_t>(waypoints.size()) > limits::kMaxWaypoints) {
    throw InputError("more than " + std::to_string(limits::kMaxWaypoints) + " waypoints");
  }
  if (const Corridor* c = options.corridor.get()) {
    if (!c->labels) throw InputError("corridor: no block labels");
    if (c->labels->width() != grid.width() || c->labels->height() != grid.height()) {
      throw InputError("corridor: the block labels are " + std::to_string(c->labels->width()) + " x " +
                       std::to_string(c->labels->height()) + ", the map is " + size);
    }
    if (c->allowed.size() != static_cast<std::size_t>(c->labels->label_count())) {
      throw InputError("corridor: the allowed set has " + std::to_string(c->allowed.size()) + " bits for " +
                       std::to_string(c->labels->label_count()) + " block labels");
    }
  }
}

SearchResult Searcher::search(const Cell& start, const Cell& goal, const std::vector<Cell>& waypoints,
                              const SearchOptions& options) {
  if (grid_.padded() != grid_cells_ || grid_.width() != grid_width_ || grid_.height() != grid_height_) {
    throw std::logic_error(
        "Searcher: its Grid was moved from, resized or replaced after the Searcher was made (a Searcher holds a "
        "reference: keep the Grid alive and in place, or make a new Searcher)");
  }
  check_search_input(grid_, start, goal, waypoints, options);
  costs_ = active_costs(grid_, options);
  const auto where = [](const Cell& c) {
    return "(" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ")";
  };
  const std::string size = std::to_string(grid_.width()) + " x " + std::to_string(grid_.height());
  SearchResult out;
  out.waypoints.reserve(waypoints.size() + 2);
  out.waypoints.push_back(start);
  for (std::size_t i = 0; i < waypoints.size(); ++i) {
    const Cell& w = waypoints[i];
    if (!grid_.in_bounds(w)) {
      throw InputError("waypoint " + std::to_string(i + 1) + " " + where(w) + " is outside the " + size + " map");
    }
    // The paper's feasibility check: waypoints on obstacles are dropped
    // (in compat mode the caller's filter has decided).
    if (options.compat == Compat::Off && (grid_.blocked(w) || (costs_ != nullptr && costs_->blocks(w.x(), w.y())))) {
      out.dropped_waypoints.push_back(w);
    } else {
      out.waypoints.push_back(w);
    }
  }
  out.waypoints.push_back(goal);

  const auto t0 = std::chrono::steady_clock::now();
  bounds_ = Bounds{};
  bounds_.max_operations = options.max_operations;
  bounds_.token = options.cancel.get();
  if (options.time_limit > 0.0) {
    bounds_.timed = true;
    // Capped at a day: a larger limit is no limit, and the sum must not overflow.
    bounds_.deadline = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                std::chrono::duration<double>(std::min(options.time_limit, 86400.0)));
  }
  // The cancel flag is cleared when the search ends, so a cancel() that came
  // just before the search began still stops it.
  struct ClearCancel {
    std::atomic<bool>& flag;
    ~ClearCancel() { flag.store(false, std::memory_order_relaxed); }
  } clear_cancel{cancel_};
  const bool deep = options.prefer_larger_g;
  // 4-connected steps all cost 1, so g is an exact integer: kept as int32 it
  // halves the g pool's memory traffic, and converts to the same double.
  const bool unit = options.diagonal == Diagonal::Never && costs_ == nullptr;
  const Heuristic heuristic = resolve_heuristic(options);
  const auto one_search = [&](const SearchOptions& opt, SearchResult& res) {
    res.heuristic = heuristic;
    switch (heuristic) {
      case Heuristic::Euclidean: dispatch<Euclidean>(deep, unit, start, goal, opt, res); break;
      case Heuristic::Octile: dispatch<Octile>(deep, unit, start, goal, opt, res); break;
      case Heuristic::Manhattan: dispatch<Manhattan>(deep, unit, start, goal, opt, res); break;
      case Heuristic::Auto: break;  // resolved above
    }
  };
  one_search(options, out);
  if (options.corridor) {
    out.corridor = true;
    out.corridor_operations = out.operations;
    if (!out.found && out.stopped == Stop::None && out.corridor_refused > 0 && options.max_operations > 0 &&
        out.operations >= options.max_operations) {
      out.stopped = Stop::Operations;  // nothing left for the full map
    } else if (!out.found && out.stopped == Stop::None && out.corridor_refused > 0) {
      // The goal is not reachable inside the corridor: the full map, and the
      // query pays for both searches (every search a query ran is counted). With no
      // cell refused the corridor search was the full search already.
      SearchOptions full_options = options;
      full_options.corridor.reset();
      // The fallback gets what is left of the query's operations (the deadline is shared).
      if (bounds_.max_operations > 0) bounds_.max_operations -= out.operations;
      SearchResult full;
      full.waypoints = out.waypoints;
      full.dropped_waypoints = out.dropped_waypoints;
      one_search(full_options, full);
      for (TargetSwitch& sw : full.switches) sw.operation += out.operations;
      full.operations += out.operations;
      full.storage += out.storage;
      full.expansions += out.expansions;
      full.rekeys += out.rekeys;
      full.peak_open = std::max(full.peak_open, out.peak_open);
      full.corridor = true;
      full.corridor_fallback = true;
      full.corridor_refused = out.corridor_refused;
      full.corridor_operations = out.operations;
      out = std::move(full);
    }
  }
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

Stop Searcher::poll(std::int64_t operations) const {
  if (bounds_.max_operations > 0 && operations >= bounds_.max_operations) return Stop::Operations;
  if (cancel_.load(std::memory_order_relaxed) || (bounds_.token != nullptr && bounds_.token->cancelled())) {
    return Stop::Cancelled;
  }
  if (bounds_.timed && std::chrono::steady_clock::now() >= bounds_.deadline) return Stop::Time;
  return Stop::None;
}

void Searcher::begin_query() {
  const std::size_t n = grid_.padded_size();
  if (!pools_ || pools_->cells != n) pools_ = take_pools(n, grid_.stride());
  if (!pools_) {
    // calloc, not std::vector::assign: a large calloc is fresh zero-filled
    // mmap memory, so there is no clearing pass before the first search and
    // pages of cells the search never generates are never made resident.
    auto fresh = std::make_unique<SearchPools>();
    fresh->status.reset(static_cast<std::uint8_t*>(std::calloc(n, 1)));
    fresh->g.reset(static_cast<unsigned char*>(std::calloc(n, sizeof(double))));
    if (!fresh->status || !fresh->g) throw std::bad_alloc();
    fresh->cells = n;
    fresh->stride = grid_.stride();
    pools_ = std::move(fresh);
  }
  SearchPools& pools = *pools_;
  if (++pools.epoch == 8) {
    // Three epoch bits: every eighth query clears what the last seven marked.
    const std::size_t stride = static_cast<std::size_t>(pools.stride);
    for (std::size_t i = 0; i < pools.dirty_count; ++i) {
      const SearchPools::DirtyBox& b = pools.dirty[i];
      for (std::int32_t y = b.y0; y <= b.y1; ++y) {
        std::uint8_t* row = pools.status.get() + static_cast<std::size_t>(y) * stride;
        std::fill(row + b.x0, row + b.x1 + 1, std::uint8_t{0});
      }
    }
    pools.dirty_count = 0;
    pools.epoch = 1;
  }
}

namespace {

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
Cell cell_at(std::uint32_t idx, std::int32_t stride) {
  return Cell(static_cast<std::int32_t>(idx % stride) - 1, static_cast<std::int32_t>(idx / stride) - 1);
}

// The record of a switch: while expanding (px, py), its neighbour in
// direction d was the target; k is the decay step after it.
TargetSwitch switch_record(std::int64_t operations, std::int64_t px, std::int64_t py, int d, std::int32_t k) {
  return TargetSwitch{operations, Cell(static_cast<std::int32_t>(px), static_cast<std::int32_t>(py)),
                      Cell(static_cast<std::int32_t>(px + kDx[d]), static_cast<std::int32_t>(py + kDy[d])), k};
}

// After a target switch every OPEN entry gets the f of the new target and
// weight (its tie key is kept, or recomputed from the same g), then the heap
// order is restored in O(n). `fvalue` already sees the new target.
// Returns the number of entries rewritten (stale ones included): the
// result's `rekeys`, work that no heap pop counts.
template <bool kPreferDeep, class G, class FValue, class Coords>
std::int64_t rekey_open(OpenList<Entry>& open, const G* gs, const FValue& fvalue, const Coords& coords) {
  for (Entry& e : open.entries()) {
    const double g = static_cast<double>(gs[key_cell(e)]);
    const auto [ex, ey] = coords(e);
    e = pack(key_bits(fvalue(ex, ey, g)), kPreferDeep ? deeper_first(g) : key_tie(e), key_cell(e));
  }
  open.reheap();
  return static_cast<std::int64_t>(open.entries().size());
}

// The path start .. goal, followed back from the goal along the parent
// directions in the status bytes, its Euclidean length and its cost.
void reconstruct_path(const std::uint8_t* status, std::int32_t stride, std::uint32_t start_idx, std::uint32_t goal_idx,
                      const float* costs, SearchResult& out) {
  for (std::uint32_t idx = goal_idx;;) {
    out.path.push_back(cell_at(idx, stride));
    if (idx == start_idx) break;
    const std::uint32_t d = (status[idx] >> 2) & 7u;
    idx -= static_cast<std::uint32_t>(kDy[d] * stride + kDx[d]);
  }
  std::reverse(out.path.begin(), out.path.end());
  for (std::size_t i = 1; i < out.path.size(); ++i) {
    const double step = Euclidean::dist(out.path[i].x() - out.path[i - 1].x(), out.path[i].y() - out.path[i - 1].y());
    out.length += step;
    // A move costs its length times the cost of the cell it enters (search.hpp).
    out.cost += costs == nullptr
                    ? step
                    : step * static_cast<double>(costs[(out.path[i].y() + 1) * stride + out.path[i].x() + 1]);
  }
}

// record_sets: the cells this query closed and those it left open, in padded
// index order (by y, then x).
void collect_sets(const std::uint8_t* status, std::size_t cells, StatusCodes codes, std::int32_t stride,
                  SearchResult& out) {
  for (std::uint32_t idx = 0; idx < cells; ++idx) {
    const std::uint32_t st = codes.state(status[idx]);
    if (st == kClosed) out.closed_cells.push_back(cell_at(idx, stride));
    if (st == kOpen) out.open_cells.push_back(cell_at(idx, stride));
  }
}

}  // namespace

template <class Metric>
void Searcher::dispatch(bool deep, bool unit, const Cell& start, const Cell& goal, const SearchOptions& opt,
                        SearchResult& out) {
  if (costs_ != nullptr) {
    deep ? run<Metric, true, double, true>(start, goal, opt, out)
         : run<Metric, false, double, true>(start, goal, opt, out);
  } else if (deep) {
    unit ? run<Metric, true, std::int32_t, false>(start, goal, opt, out)
         : run<Metric, true, double, false>(start, goal, opt, out);
  } else {
    unit ? run<Metric, false, std::int32_t, false>(start, goal, opt, out)
         : run<Metric, false, double, false>(start, goal, opt, out);
  }
}

template <class Metric, bool kPreferDeep, class G, bool kCosts>
void Searcher::run(const Cell& start, const Cell& goal, const SearchOptions& opt, SearchResult& out) {
  static_assert(!kCosts || std::is_same<G, double>::value, "costed steps need a double g");
  const std::uint8_t* cells = grid_.padded();
  // Costs (search.hpp): the cost of each padded cell, +inf blocking it.
  const float* const costs = kCosts ? costs_->padded() : nullptr;
  const std::int32_t height = grid_.height();
  const std::int32_t stride = grid_.stride();
  begin_query();
  SearchPools& pools = *pools_;
  std::uint8_t* const status = pools.status.get();
  G* const gs = reinterpret_cast<G*>(pools.g.get());
  // A local copy of the epoch: stores through `status` could alias the members.
  const StatusCodes codes{pools.epoch << 5};
  TouchedBox touched{pools};

  std::int32_t offsets[8];
  double steps[8];
  for (int d = 0; d < 8; ++d) {
    offsets[d] = kDy[d] * stride + kDx[d];
    steps[d] = (kDx[d] != 0 && kDy[d] != 0) ? kSqrt2 : 1.0;
  }
  const int* dirs = nullptr;
  int ndirs = 8;
  static constexpr int kAll[8] = {0, 1, 2, 3, 4, 5, 6, 7};
  if (opt.diagonal == Diagonal::Never) {
    dirs = kCardinal;
    ndirs = 4;
  } else {
    dirs = kAll;
  }
  const bool corner_rule = opt.diagonal == Diagonal::NoCornerCut;
  // The corridor (search.hpp): labels in the grid's padded layout, so a
  // generated cell's label is read at the index the loop already has; null
  // for the whole map. `search` checked the bitset covers every label.
  const std::int32_t* const corridor_labels = opt.corridor ? opt.corridor->labels->padded() : nullptr;
  const std::vector<bool>* const corridor_allowed = opt.corridor ? &opt.corridor->allowed : nullptr;
  const std::uint32_t label_count =
      opt.corridor ? static_cast<std::uint32_t>(opt.corridor->allowed.size()) : std::uint32_t{0};

  const auto& targets = out.waypoints;
  const std::uint32_t goal_idx = grid_.index(goal.x(), goal.y());
  std::size_t ti = 1;
  Cell target = targets[ti];
  std::uint32_t target_idx = grid_.index(target.x(), target.y());
  std::int32_t k = 0;
  // With no usable waypoint the target list is [start, goal] and the search
  // is plain A* (no second goal term), as the reference A* baseline; the
  // published LLM-A* keeps the goal as its target then (compat rule 3).
  const bool guided = targets.size() > 2 || opt.compat == Compat::LlmAstar;
  const std::vector<double> weights = guided ? waypoint_weights(opt.decay, opt.alpha, targets) : std::vector<double>{};
  // Both heuristic terms are scaled by the least cell cost, so h stays a
  // lower bound on the cost to go (1.0 without costs: no bit changes).
  const double scale = kCosts ? costs_->least() : 1.0;
  const auto target_weight = [&]() {
    if (!guided || (opt.admissible_finish && target_idx == goal_idx)) return 0.0;
    return weights[static_cast<std::size_t>(k)] * scale;
  };
  double wk = target_weight();
  const double w = opt.weight * scale;
  const std::int64_t gx = goal.x(), gy = goal.y();

  // f = g + (w * h(goal) + alpha^k * h(target)), the bracket summed first as
  // in the reference code (f ties are common; the order of sums decides them).
  // With wk == 0 (plain A*, or admissible_finish on the goal) the target term
  // is exactly +0.0 and adding it changes no bit, so it is left out.
  const auto fvalue = [&](std::int64_t x, std::int64_t y, double g) {
    const double to_goal = w * Metric::dist(x - gx, y - gy);
    if (wk == 0.0) return g + to_goal;
    return g + (to_goal + wk * Metric::dist(x - target.x(), y - target.y()));
  };
  const auto entry = [](double f, double g, std::uint32_t order, std::uint32_t cell) {
    if constexpr (kPreferDeep) {
      static_cast<void>(order);
      return pack(key_bits(f), deeper_first(g), cell);
    } else {
      static_cast<void>(g);
      return pack(key_bits(f), order, cell);
    }
  };
  // (x, y) of an entry's cell: from the order key, or from the padded index.
  const auto coords = [&](const Entry& e) {
    if constexpr (kPreferDeep) {
      const std::uint32_t c = key_cell(e);
      return std::pair<std::int64_t, std::int64_t>(c % stride - 1, c / stride - 1);
    } else {
      const std::uint32_t o = key_tie(e);
      return std::pair<std::int64_t, std::int64_t>(o / height, o % height);
    }
  };
  const auto order_of = [&](std::int64_t x, std::int64_t y) {
    return static_cast<std::uint32_t>(x * height + y);
  };

  OpenList<Entry> open;
  // The counters live in locals, written to `out` once at the end: status
  // bytes are stored through a uint8_t pointer, which may alias anything, so
  // counters in `out` would be reloaded and stored around every such store.
  std::int64_t open_count = 0, operations = 0, storage = 0, expansions = 0, peak_open = 0, rekeys = 0, refused = 0;
  const std::uint32_t start_idx = grid_.index(start.x(), start.y());
  status[start_idx] = codes.mark(kOpen, 0);  // the start has no parent; its direction is never read
  touched.add(start.x(), start.y());
  gs[start_idx] = G{0};
  storage = 1;
  open_count = 1;
  peak_open = 1;
  open.push(entry(fvalue(start.x(), start.y(), 0.0), 0.0, order_of(start.x(), start.y()), start_idx));

  // Bypass: the best entry an expansion creates is not pushed when it is
  // before OPEN's top; it is then the next pop, taken straight from here
  // (along corridors and f-tie chains, most pops are). Any exact priority
  // queue pops the minimum of its keys, so the pop sequence is unchanged; the
  // heap just holds one entry fewer and skips a push and a sift-down.
  bool have_next = false;
  Entry next_entry{};
  // The bounds are polled when `operations` reaches poll_at (search.hpp
  // kPollOperations): one compare per pop in the loop, the rest out of it.
  // The first poll is at 0, so a cancelled token stops before any pop.
  std::int64_t poll_at = 0;
  const std::int64_t op_limit =
      bounds_.max_operations > 0 ? bounds_.max_operations : std::numeric_limits<std::int64_t>::max();

  while (have_next || !open.empty()) {
    if (__builtin_expect(operations >= poll_at, 0)) {
      out.stopped = poll(operations);
      if (out.stopped != Stop::None) break;
      poll_at = operations + std::min<std::int64_t>(kPollOperations, op_limit - operations);
    }
    Entry top;
    if (have_next) {
      top = next_entry;
      have_next = false;
    } else {
      top = open.top();
      open.pop();
    }
    if (!open.empty()) {
      // The next pop is usually the new top: start loading its rows now, so
      // they arrive while this node is expanded (OPEN jumps across the map,
      // and a row above or below is a cache miss otherwise).
      const std::uint32_t next = key_cell(open.top());
      for (const std::uint32_t row : {next - stride, next, next + stride}) {
        __builtin_prefetch(cells + row);
        __builtin_prefetch(status + row);
      }
      __builtin_prefetch(gs + next);
      if constexpr (kCosts) {
        for (const std::uint32_t row : {next - stride, next, next + stride}) __builtin_prefetch(costs + row);
      }
    }
    std::uint8_t& cur = status[key_cell(top)];
    if (codes.state(cur) == kClosed) {
      // Stale entry. The reference pops it, counts it, and scans its
      // neighbours again (no g can improve, but the target check runs).
      if (opt.skip_stale) continue;
      ++operations;
      // That scan can change nothing else: the first expansion generated
      // every neighbour and relaxed it to at most g + step, and g values only
      // fall. So with no switch possible (the target is the goal) it is
      // skipped; the counts and the result are the same.
      if (target_idx == goal_idx) continue;
    } else {
      cur = static_cast<std::uint8_t>((cur & ~3u) | kClosed);  // keeps its parent direction
      --open_count;
      ++expansions;
      ++operations;
    }
    if (key_cell(top) == goal_idx) {
      out.found = true;
      break;
    }
    const auto [px, py] = coords(top);
    touched.add(px, py);
    const G gcur = gs[key_cell(top)];
    bool have_best = false;  // the best entry this expansion created, not yet pushed
    Entry best{};
    for (int j = 0; j < ndirs; ++j) {
      const int d = dirs[j];
      const std::uint32_t nidx = key_cell(top) + offsets[d];
      const std::uint8_t code = cells[nidx];
      if (code == kOutside) continue;  // not part of the map: never generated
      // A cell costing +inf is blocked, for the move and for the corner rule.
      const auto passable = [&](std::uint32_t i) {
        if constexpr (kCosts) {
          return cells[i] == kFree && costs[i] < CellCosts::kInf;
        } else {
          return cells[i] == kFree;
        }
      };
      bool move_ok = kCosts ? passable(nidx) : code == kFree;
      if (move_ok && corner_rule && kDx[d] != 0 && kDy[d] != 0) {
        move_ok = passable(key_cell(top) + kDx[d]) && passable(key_cell(top) + kDy[d] * stride);
      }
      if (nidx == target_idx && target_idx != goal_idx && (move_ok || !opt.switch_on_free_only)) {
        ++ti;
        ++k;
        target = targets[ti];
        target_idx = grid_.index(target.x(), target.y());
        wk = target_weight();
        out.switches.push_back(switch_record(operations, px, py, d, k));
        if (have_best) {  // every entry is re-keyed: it must be in OPEN
          open.push(best);
          have_best = false;
        }
        rekeys += rekey_open<kPreferDeep>(open, gs, fvalue, coords);
      }
      if (corridor_labels != nullptr && nidx != goal_idx) {
        // One label read and one bit test; a negative label (no block) reads
        // as a huge unsigned one and fails the range test.
        const auto label = static_cast<std::uint32_t>(corridor_labels[nidx]);
        if (label >= label_count || !(*corridor_allowed)[label]) {
          ++refused;
          continue;  // as outside the map
        }
      }
      std::uint8_t& nb = status[nidx];
      const std::uint32_t st = codes.state(nb);
      if (st == kClosed) continue;
      if (st == 0) ++storage;
      if (!move_ok) {
        if (st == 0) nb = codes.mark(kGenerated, 0);
        continue;
      }
      // A cell generated only as blocked (or as a corner-cut diagonal) has
      // no g yet: it is infinite.
      G ng;
      if constexpr (kCosts) {
        ng = gcur + steps[d] * static_cast<double>(costs[nidx]);  // the entered cell's cost
      } else {
        ng = gcur + static_cast<G>(steps[d]);
      }
      if (st == kOpen ? ng < gs[nidx] : true) {
        gs[nidx] = ng;
        nb = codes.mark(kOpen, d);
        if (st != kOpen) {
          if (++open_count > peak_open) peak_open = open_count;
        }
        const std::int64_t nx = px + kDx[d], ny = py + kDy[d];
        const Entry e = entry(fvalue(nx, ny, ng), ng, order_of(nx, ny), nidx);
        if (!have_best) {
          best = e;
          have_best = true;
        } else if (key_before(e, best)) {
          open.push(best);
          best = e;
        } else {
          open.push(e);
        }
      }
    }
    if (have_best) {
      if (open.empty() || key_before(best, open.top())) {
        next_entry = best;
        have_next = true;
      } else {
        open.push(best);
      }
    }
  }
  out.operations = operations;
  out.storage = storage;
  out.expansions = expansions;
  out.peak_open = peak_open;
  out.target_switches = k;
  out.rekeys = rekeys;
  out.corridor_refused = refused;

  if (out.found) reconstruct_path(status, stride, start_idx, goal_idx, costs, out);
  if (opt.record_sets) collect_sets(status, pools.cells, codes, stride, out);
}

SearchResult search(const Grid& grid, const Cell& start, const Cell& goal, const std::vector<Cell>& waypoints,
                    const SearchOptions& options) {
  Searcher searcher(grid);
  return searcher.search(start, goal, waypoints, options);
}

std::vector<SearchResult> search_batch(const Grid& grid, const std::vector<QuerySpec>& queries,
                                       const SearchOptions& options, unsigned threads) {
  std::vector<SearchResult> results(queries.size());
  if (queries.empty()) return results;
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  threads = std::min<unsigned>(threads, static_cast<unsigned>(queries.size()));
  std::atomic<std::size_t> next{0};
  std::vector<std::exception_ptr> errors(queries.size());
  const auto worker = [&]() {
    Searcher searcher(grid);
    for (std::size_t i = next++; i < queries.size(); i = next++) {
      try {
        results[i] = searcher.search(queries[i].start, queries[i].goal, queries[i].waypoints, options);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  for (std::size_t i = 0; i < errors.size(); ++i) {
    if (!errors[i]) continue;
    try {
      std::rethrow_exception(errors[i]);
    } catch (const InputError& e) {
      throw InputError("query " + std::to_string(i) + ": " + e.what());
    }
  }
  return results;
}

bool segment_free(const Grid& grid, const Cell& a, const Cell& b) {
  if (!grid.in_bounds(a) || !grid.in_bounds(b)) return false;
  // Walk the cells whose open squares the segment meets (cell boundaries at
  // half-integers). Doubled coordinates keep every comparison in integers;
  // passing exactly through a corner enters neither side cell, as a
  // diagonal step does under Diagonal::Always.
  std::int64_t x = a.x(), y = a.y();
  const std::int64_t dx = b.x() - a.x(), dy = b.y() - a.y();
  const std::int64_t sx = dx > 0 ? 1 : -1, sy = dy > 0 ? 1 : -1;
  const std::int64_t adx = std::llabs(dx), ady = std::llabs(dy);
  if (grid.blocked(static_cast<std::int32_t>(x), static_cast<std::int32_t>(y))) return false;
  // Parameter of the next boundary crossing along each axis, as numerator over
  // the common denominator 2*adx*ady: tx = (2i+1)*ady, ty = (2j+1)*adx.
  std::int64_t ix = 0, iy = 0;
  while (ix < adx || iy < ady) {
    const std::int64_t tx = ix < adx ? (2 * ix + 1) * ady : std::numeric_limits<std::int64_t>::max();
    const std::int64_t ty = iy < ady ? (2 * iy + 1) * adx : std::numeric_limits<std::int64_t>::max();
    if (tx < ty) {
      x += sx;
      ++ix;
    } else if (ty < tx) {
      y += sy;
      ++iy;
    } else {
      x += sx;
      y += sy;
      ++ix;
      ++iy;
    }
    if (grid.blocked(static_cast<std::int32_t>(x), static_cast<std::int32_t>(y))) return false;
  }
  return true;
}

}  // namespace mmp
