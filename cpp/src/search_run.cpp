// Searcher::run, the search loop of one query (search.hpp), cut along its
// seams: the query's state (QueryLoop), neighbour generation, the target
// switch and the finish. The pieces are forced inline, so each instantiation
// compiles to the one loop it was written as: the loop's counters and
// pointers stay in registers (a call taking them by reference would make
// every status byte stored, a uint8_t that may alias anything, reload them).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include "mmp/open_list.hpp"
#include "mmp/search.hpp"
#include "mmp/search_moves.hpp"
#include "mmp/search_pools.hpp"
#include "mmp/search_status.hpp"

namespace mmp {

using search_detail::cell_at;
using search_detail::deeper_first;
using search_detail::Entry;
using search_detail::Euclidean;
using search_detail::kClosed;
using search_detail::kDx;
using search_detail::kDy;
using search_detail::key_before;
using search_detail::key_bits;
using search_detail::key_cell;
using search_detail::key_tie;
using search_detail::kGenerated;
using search_detail::kOpen;
using search_detail::Manhattan;
using search_detail::Octile;
using search_detail::OpenList;
using search_detail::pack;
using search_detail::StatusCodes;
using search_detail::TouchedBox;

namespace {

// The move rule of a query (SearchOptions::diagonal): the moves it tries, as
// padded index offsets and step lengths.
struct Moves {
  std::int32_t offsets[8];
  double steps[8];
  const int* dirs;   // all eight, or the four cardinal ones under Diagonal::Never
  int count;         // of dirs
  bool corner_rule;  // NoCornerCut: a diagonal move needs both side cells passable
};

MMP_ALWAYS_INLINE Moves moves_for(Diagonal diagonal, std::int32_t stride) {
  Moves m{};
  for (int d = 0; d < 8; ++d) {
    m.offsets[d] = kDy[d] * stride + kDx[d];
    m.steps[d] = (kDx[d] != 0 && kDy[d] != 0) ? search_detail::kSqrt2 : 1.0;
  }
  if (diagonal == Diagonal::Never) {
    m.dirs = search_detail::kCardinal;
    m.count = 4;
  } else {
    m.dirs = search_detail::kAllMoves;
    m.count = 8;
  }
  m.corner_rule = diagonal == Diagonal::NoCornerCut;
  return m;
}

// The corridor (search.hpp): labels in the grid's padded layout, so a
// generated cell's label is read at the index the loop already has; no
// labels for the whole map. `search` checked the bitset covers every label.
struct CorridorTest {
  const std::int32_t* labels;  // null: the whole map
  const std::vector<bool>* allowed;
  std::uint32_t label_count;

  // One label read and one bit test; a negative label (no block) reads as a
  // huge unsigned one and fails the range test.
  bool refuses(std::uint32_t idx) const {
    const auto label = static_cast<std::uint32_t>(labels[idx]);
    return label >= label_count || !(*allowed)[label];
  }
};

// The target switch's state (search.hpp): the current target of the list
// [start, w_1 .. w_n, goal], the decay step k, and the weight of f's
// waypoint term while it is the target.
struct Targets {
  const Grid* grid;
  const Cell* list;        // out.waypoints
  const double* weights;   // waypoint_weights(...), null unless guided
  std::uint32_t goal_idx;  // the goal's padded index
  // Both heuristic terms are scaled by the least cell cost, so h stays a
  // lower bound on the cost to go (1.0 without costs: no bit changes).
  double scale;
  // With no usable waypoint the target list is [start, goal] and the search
  // is plain A* (no second goal term), as the reference A* baseline; the
  // published LLM-A* keeps the goal as its target then (compat rule 3).
  bool guided;
  bool admissible_finish;  // SearchOptions::admissible_finish
  std::size_t ti;          // list[ti] is the target
  Cell target;
  std::uint32_t target_idx;
  std::int32_t k;  // the decay step
  double wk;       // the waypoint term's weight now (0: no term)

  double weight() const {
    if (!guided || (admissible_finish && target_idx == goal_idx)) return 0.0;
    return weights[static_cast<std::size_t>(k)] * scale;
  }
  // The next target of the list, one decay step on.
  void advance() {
    ++ti;
    ++k;
    target = list[ti];
    target_idx = grid->index(target.x(), target.y());
    wk = weight();
  }
};

// The counters of a query, kept in the loop and written to the result once
// at the end (finish): status bytes are stored through a uint8_t pointer,
// which may alias anything, so counters in the result would be reloaded and
// stored around every such store.
struct Counters {
  std::int64_t open_count = 0, operations = 0, storage = 0, expansions = 0, peak_open = 0, rekeys = 0, refused = 0;
};

// What one query's loop reads (the padded memory, the move rule, the
// corridor, f's terms) and the state it keeps (targets, counters); one
// instantiation per metric, tie rule, g type and cost rule (search.hpp).
template <class Metric, bool kPreferDeep, class G, bool kCosts>
struct QueryLoop {
  const std::uint8_t* cells;
  const float* costs;  // kCosts: the cost of each padded cell, +inf blocking it
  std::uint8_t* status;
  G* gs;
  // A local copy of the epoch: stores through `status` could alias the pools.
  StatusCodes codes;
  std::int32_t height, stride;
  Moves moves;
  CorridorTest corridor;
  bool switch_on_free_only;
  double w;  // f's goal term: w * h(goal), w the weight times the scale
  std::int64_t gx, gy;
  Targets targets;
  Counters n;

  // f = g + (w * h(goal) + alpha^k * h(target)), the bracket summed first as
  // in the reference code (f ties are common; the order of sums decides them).
  // With wk == 0 (plain A*, or admissible_finish on the goal) the target term
  // is exactly +0.0 and adding it changes no bit, so it is left out.
  double fvalue(std::int64_t x, std::int64_t y, double g) const {
    const double to_goal = w * Metric::dist(x - gx, y - gy);
    if (targets.wk == 0.0) return g + to_goal;
    return g + (to_goal + targets.wk * Metric::dist(x - targets.target.x(), y - targets.target.y()));
  }
  static Entry entry(double f, double g, std::uint32_t order, std::uint32_t cell) {
    if constexpr (kPreferDeep) {
      static_cast<void>(order);
      return pack(key_bits(f), deeper_first(g), cell);
    } else {
      static_cast<void>(g);
      return pack(key_bits(f), order, cell);
    }
  }
  // (x, y) of an entry's cell: from the order key, or from the padded index.
  std::pair<std::int64_t, std::int64_t> coords(const Entry& e) const {
    if constexpr (kPreferDeep) {
      const std::uint32_t c = key_cell(e);
      return std::pair<std::int64_t, std::int64_t>(c % stride - 1, c / stride - 1);
    } else {
      const std::uint32_t o = key_tie(e);
      return std::pair<std::int64_t, std::int64_t>(o / height, o % height);
    }
  }
  std::uint32_t order_of(std::int64_t x, std::int64_t y) const { return static_cast<std::uint32_t>(x * height + y); }
  // A cell costing +inf is blocked, for the move and for the corner rule.
  bool passable(std::uint32_t i) const {
    if constexpr (kCosts) {
      return cells[i] == kFree && costs[i] < CellCosts::kInf;
    } else {
      return cells[i] == kFree;
    }
  }
};

template <class Loop>
MMP_ALWAYS_INLINE void init_loop(Loop& q, const Grid& grid, const CellCosts* costs, const SearchPools& pools,
                                 const SearchOptions& opt, const Cell& goal, const std::vector<Cell>& targets,
                                 const std::vector<double>& weights, bool guided) {
  q.cells = grid.padded();
  q.costs = costs != nullptr ? costs->padded() : nullptr;
  q.status = pools.status.get();
  q.gs = reinterpret_cast<decltype(q.gs)>(pools.g.get());
  q.codes = StatusCodes{pools.epoch << 5};
  q.height = grid.height();
  q.stride = grid.stride();
  q.moves = moves_for(opt.diagonal, q.stride);
  q.corridor = opt.corridor ? CorridorTest{opt.corridor->labels->padded(), &opt.corridor->allowed,
                                           static_cast<std::uint32_t>(opt.corridor->allowed.size())}
                            : CorridorTest{nullptr, nullptr, 0};
  q.switch_on_free_only = opt.switch_on_free_only;
  const double scale = costs != nullptr ? costs->least() : 1.0;
  q.w = opt.weight * scale;
  q.gx = goal.x();
  q.gy = goal.y();
  Targets& t = q.targets;
  t.grid = &grid;
  t.list = targets.data();
  t.weights = guided ? weights.data() : nullptr;
  t.goal_idx = grid.index(goal.x(), goal.y());
  t.scale = scale;
  t.guided = guided;
  t.admissible_finish = opt.admissible_finish;
  t.ti = 1;
  t.target = targets[1];
  t.target_idx = grid.index(t.target.x(), t.target.y());
  t.k = 0;
  t.wk = t.weight();
}

// After a target switch every OPEN entry gets the f of the new target and
// weight (its tie key is kept, or recomputed from the same g), then the heap
// order is restored in O(n). `q.fvalue` already sees the new target.
// Returns the number of entries rewritten (stale ones included): the
// result's `rekeys`, work that no heap pop counts.
template <bool kPreferDeep, class Loop>
MMP_ALWAYS_INLINE std::int64_t rekey_open(OpenList<Entry>& open, const Loop& q) {
  for (Entry& e : open.entries()) {
    const double g = static_cast<double>(q.gs[key_cell(e)]);
    const auto [ex, ey] = q.coords(e);
    e = pack(key_bits(q.fvalue(ex, ey, g)), kPreferDeep ? deeper_first(g) : key_tie(e), key_cell(e));
  }
  open.reheap();
  return static_cast<std::int64_t>(open.entries().size());
}

// The best entry an expansion has created and not yet pushed (the bypass:
// Searcher::run).
struct Best {
  bool have = false;
  Entry entry{};
};

// The target switch (search.hpp): while expanding (px, py), its neighbour in
// direction d was the target. The next target and decay step, the switch
// recorded, and every OPEN entry re-keyed at once (so the expansion's
// unpushed best goes into OPEN first).
template <bool kPreferDeep, class Loop>
MMP_ALWAYS_INLINE void switch_target(Loop& q, std::int64_t px, std::int64_t py, int d, OpenList<Entry>& open,
                                     Best& best, std::vector<TargetSwitch>& switches) {
  q.targets.advance();
  switches.push_back(TargetSwitch{q.n.operations, Cell(static_cast<std::int32_t>(px), static_cast<std::int32_t>(py)),
                                  Cell(static_cast<std::int32_t>(px + kDx[d]), static_cast<std::int32_t>(py + kDy[d])),
                                  q.targets.k});
  if (best.have) {  // every entry is re-keyed: it must be in OPEN
    open.push(best.entry);
    best.have = false;
  }
  q.n.rekeys += rekey_open<kPreferDeep>(open, q);
}

// Neighbour generation: the expansion of `top`, at (px, py) with g = gcur.
// Each move in the reference's order: the target switch check first (before
// the corridor, closed and obstacle checks: search.hpp), then the corridor
// test, then the cell is generated (storage counts it once, blocked or
// not) and, on a free move that improves its g, opened. Every new entry but
// the best is pushed; the best is returned (the bypass).
template <class Metric, bool kPreferDeep, class G, bool kCosts>
MMP_ALWAYS_INLINE Best generate_neighbours(QueryLoop<Metric, kPreferDeep, G, kCosts>& q, Entry top, std::int64_t px,
                                           std::int64_t py, OpenList<Entry>& open,
                                           std::vector<TargetSwitch>& switches) {
  const std::uint32_t top_idx = key_cell(top);
  const G gcur = q.gs[top_idx];
  const std::uint32_t goal_idx = q.targets.goal_idx;
  Best best;
  for (int j = 0; j < q.moves.count; ++j) {
    const int d = q.moves.dirs[j];
    const std::uint32_t nidx = top_idx + q.moves.offsets[d];
    const std::uint8_t code = q.cells[nidx];
    if (code == kOutside) continue;  // not part of the map: never generated
    bool move_ok = kCosts ? q.passable(nidx) : code == kFree;
    if (move_ok && q.moves.corner_rule && kDx[d] != 0 && kDy[d] != 0) {
      move_ok = q.passable(top_idx + kDx[d]) && q.passable(top_idx + kDy[d] * q.stride);
    }
    if (nidx == q.targets.target_idx && q.targets.target_idx != goal_idx && (move_ok || !q.switch_on_free_only)) {
      switch_target<kPreferDeep>(q, px, py, d, open, best, switches);
    }
    if (q.corridor.labels != nullptr && nidx != goal_idx && q.corridor.refuses(nidx)) {
      ++q.n.refused;
      continue;  // as outside the map
    }
    std::uint8_t& nb = q.status[nidx];
    const std::uint32_t st = q.codes.state(nb);
    if (st == kClosed) continue;
    if (st == 0) ++q.n.storage;
    if (!move_ok) {
      if (st == 0) nb = q.codes.mark(kGenerated, 0);
      continue;
    }
    // A cell generated only as blocked (or as a corner-cut diagonal) has
    // no g yet: it is infinite.
    G ng;
    if constexpr (kCosts) {
      ng = gcur + q.moves.steps[d] * static_cast<double>(q.costs[nidx]);  // the entered cell's cost
    } else {
      ng = gcur + static_cast<G>(q.moves.steps[d]);
    }
    if (st == kOpen ? ng < q.gs[nidx] : true) {
      q.gs[nidx] = ng;
      nb = q.codes.mark(kOpen, d);
      if (st != kOpen) {
        if (++q.n.open_count > q.n.peak_open) q.n.peak_open = q.n.open_count;
      }
      const std::int64_t nx = px + kDx[d], ny = py + kDy[d];
      const Entry e = q.entry(q.fvalue(nx, ny, ng), ng, q.order_of(nx, ny), nidx);
      if (!best.have) {
        best.entry = e;
        best.have = true;
      } else if (key_before(e, best.entry)) {
        open.push(best.entry);
        best.entry = e;
      } else {
        open.push(e);
      }
    }
  }
  return best;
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

// The finish: the counters into the result, the path when the goal was
// reached, and the closed and open sets when asked for.
template <class Loop>
MMP_ALWAYS_INLINE void finish(const Loop& q, std::uint32_t start_idx, std::size_t pool_cells, bool record_sets,
                              SearchResult& out) {
  out.operations = q.n.operations;
  out.storage = q.n.storage;
  out.expansions = q.n.expansions;
  out.peak_open = q.n.peak_open;
  out.target_switches = q.targets.k;
  out.rekeys = q.n.rekeys;
  out.corridor_refused = q.n.refused;
  if (out.found) reconstruct_path(q.status, q.stride, start_idx, q.targets.goal_idx, q.costs, out);
  if (record_sets) collect_sets(q.status, pool_cells, q.codes, q.stride, out);
}

}  // namespace

void Searcher::dispatch(Heuristic heuristic, bool deep, bool unit, const Cell& start, const Cell& goal,
                        const SearchOptions& opt, SearchResult& out) {
  switch (heuristic) {
    case Heuristic::Euclidean: dispatch_loop<Euclidean>(deep, unit, start, goal, opt, out); break;
    case Heuristic::Octile: dispatch_loop<Octile>(deep, unit, start, goal, opt, out); break;
    case Heuristic::Manhattan: dispatch_loop<Manhattan>(deep, unit, start, goal, opt, out); break;
    case Heuristic::Auto: break;  // resolved by the caller
  }
}

template <class Metric>
void Searcher::dispatch_loop(bool deep, bool unit, const Cell& start, const Cell& goal, const SearchOptions& opt,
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

// The loop: pop (or take the bypassed best), skip or count a stale entry,
// close, stop at the goal, generate the neighbours; then the finish.
template <class Metric, bool kPreferDeep, class G, bool kCosts>
void Searcher::run(const Cell& start, const Cell& goal, const SearchOptions& opt, SearchResult& out) {
  static_assert(!kCosts || std::is_same<G, double>::value, "costed steps need a double g");
  begin_query();
  SearchPools& pools = *pools_;
  TouchedBox touched{pools};
  const auto& targets = out.waypoints;
  const bool guided = targets.size() > 2 || opt.compat == Compat::LlmAstar;
  const std::vector<double> weights = guided ? waypoint_weights(opt.decay, opt.alpha, targets) : std::vector<double>{};
  QueryLoop<Metric, kPreferDeep, G, kCosts> q;
  init_loop(q, grid_, kCosts ? costs_ : nullptr, pools, opt, goal, targets, weights, guided);
  const std::uint32_t goal_idx = q.targets.goal_idx;

  OpenList<Entry> open;
  const std::uint32_t start_idx = grid_.index(start.x(), start.y());
  q.status[start_idx] = q.codes.mark(kOpen, 0);  // the start has no parent; its direction is never read
  touched.add(start.x(), start.y());
  q.gs[start_idx] = G{0};
  q.n.storage = 1;
  q.n.open_count = 1;
  q.n.peak_open = 1;
  open.push(q.entry(q.fvalue(start.x(), start.y(), 0.0), 0.0, q.order_of(start.x(), start.y()), start_idx));

  // Bypass: the best entry an expansion creates is not pushed when it is
  // before OPEN's top; it is then the next pop, taken straight from here
  // (along corridors and f-tie chains, most pops are). Any exact priority
  // queue pops the minimum of its keys, so the pop sequence is unchanged; the
  // heap just holds one entry fewer and skips a push and a sift-down.
  Best next;
  // The bounds are polled when `operations` reaches poll_at (search.hpp
  // kPollOperations): one compare per pop in the loop, the rest out of it.
  // The first poll is at 0, so a cancelled token stops before any pop.
  std::int64_t poll_at = 0;
  const std::int64_t op_limit =
      bounds_.max_operations > 0 ? bounds_.max_operations : std::numeric_limits<std::int64_t>::max();

  while (next.have || !open.empty()) {
    if (__builtin_expect(q.n.operations >= poll_at, 0)) {
      out.stopped = poll(q.n.operations);
      if (out.stopped != Stop::None) break;
      poll_at = q.n.operations + std::min<std::int64_t>(kPollOperations, op_limit - q.n.operations);
    }
    Entry top;
    if (next.have) {
      top = next.entry;
      next.have = false;
    } else {
      top = open.top();
      open.pop();
    }
    if (!open.empty()) {
      // The next pop is usually the new top: start loading its rows now, so
      // they arrive while this node is expanded (OPEN jumps across the map,
      // and a row above or below is a cache miss otherwise).
      const std::uint32_t ahead = key_cell(open.top());
      for (const std::uint32_t row : {ahead - q.stride, ahead, ahead + q.stride}) {
        __builtin_prefetch(q.cells + row);
        __builtin_prefetch(q.status + row);
      }
      __builtin_prefetch(q.gs + ahead);
      if constexpr (kCosts) {
        for (const std::uint32_t row : {ahead - q.stride, ahead, ahead + q.stride}) __builtin_prefetch(q.costs + row);
      }
    }
    std::uint8_t& cur = q.status[key_cell(top)];
    if (q.codes.state(cur) == kClosed) {
      // Stale entry. The reference pops it, counts it, and scans its
      // neighbours again (no g can improve, but the target check runs).
      if (opt.skip_stale) continue;
      ++q.n.operations;
      // That scan can change nothing else: the first expansion generated
      // every neighbour and relaxed it to at most g + step, and g values only
      // fall. So with no switch possible (the target is the goal) it is
      // skipped; the counts and the result are the same.
      if (q.targets.target_idx == goal_idx) continue;
    } else {
      cur = static_cast<std::uint8_t>((cur & ~3u) | kClosed);  // keeps its parent direction
      --q.n.open_count;
      ++q.n.expansions;
      ++q.n.operations;
    }
    if (key_cell(top) == goal_idx) {
      out.found = true;
      break;
    }
    const auto [px, py] = q.coords(top);
    touched.add(px, py);
    const Best best = generate_neighbours(q, top, px, py, open, out.switches);
    if (best.have) {
      if (open.empty() || key_before(best.entry, open.top())) {
        next = best;
      } else {
        open.push(best.entry);
      }
    }
  }
  finish(q, start_idx, pools.cells, opt.record_sets, out);
}

}  // namespace mmp
