#include "mmp/search.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <limits>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>

#include "mmp/errors.hpp"
#include "mmp/limits.hpp"
#include "mmp/message_text.hpp"
#include "mmp/search_moves.hpp"
#include "mmp/search_pools.hpp"

namespace mmp {

using search_detail::Euclidean;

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
    dispatch(heuristic, deep, unit, start, goal, opt, res);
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
