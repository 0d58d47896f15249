#pragma once
// The one search engine: A* (no waypoints), LLM-A* (waypoints, alpha = 1) and
// MMP-A* (waypoints, alpha in (0, 1)).
//
//   f(s) = g(s) + (w * h(s, goal) + alpha^k * h(s, t_k))
//
// over the target list [start, w_1, ..., w_n, goal]; with no usable waypoint
// (n = 0) the waypoint term is absent and this is plain A*. Reference mode (the
// default options) follows the paper's Algorithm 1 and the authors' code
// exactly, so that operation and storage counts are comparable with theirs:
//  - the current target advances (k += 1) when a neighbour generated while
//    expanding a node equals it and it is not the goal; the check comes before
//    the closed/obstacle checks, and every OPEN entry is re-keyed at once;
//  - neighbours in the order (-1,0) (-1,1) (0,1) (1,1) (1,0) (1,-1) (0,-1) (-1,-1);
//  - OPEN ties broken by smaller x, then smaller y;
//  - stale heap entries are popped, counted and re-scanned (their neighbours
//    are generated again, which can advance the target), closed nodes are
//    never reopened;
//  - operations = heap pops, storage = start + distinct generated cells
//    (blocked ones included);
//  - rekeys (beside operations, never in them): OPEN entries rewritten at
//    target switches. Re-keying is eager (docs/design.md section 2): at a
//    switch every heap entry, stale ones included, gets its new f in place
//    and the heap is rebuilt with make_heap; nothing is popped or pushed
//    again, so none of that work is a heap pop and `operations` (the paper's
//    count) never saw it. rekeys is that work, one per entry rewritten.
//
// Corridor (SearchOptions::corridor, docs/design.md section 5.8): the search is restricted to
// the cells whose block label is in an allowed set. The labels are built once
// per map (BlockLabels, in the grid's padded layout), so the test per
// generated cell is one label read at the index the search already has and
// one bit test; no mask is made per query. Rules:
//  - a cell outside the corridor is treated as a cell outside the map: never
//    generated (not in storage), never opened; moves between corridor cells
//    follow the full map's diagonal rule (no-corner-cut looks at obstacles,
//    not at the corridor);
//  - the start and the goal are always allowed, whatever their labels;
//  - the target switch is checked before the corridor test, so a waypoint
//    outside the corridor is still reached (on generation), never entered;
//  - if the goal is not reached inside the corridor and the corridor kept
//    the search from some cell (corridor_refused > 0; with none refused the
//    corridor search was the full search), the query is searched
//    again on the full map (same options, no corridor): the result is the
//    full search's (path, switches, waypoints, sets; switch operation
//    numbers offset by the corridor search's operations), operations,
//    storage, expansions and rekeys are the sums of both searches (the
//    query's cost), peak_open the larger, corridor_fallback is true and
//    corridor_operations says what the corridor search cost.
//
// Costs (SearchOptions::costs, else Grid::costs(); mmp/cell_costs.hpp,
// docs/design.md section 5.9): a move costs its step length times the cost
// of the cell it enters, a cell costing +inf is blocked (for moves, the
// corner rule, start, goal and waypoints), and both heuristic terms are
// scaled by the least cost, so A* stays optimal. With none, every count is
// what it was without them: the loop is a template on costs, and the scale
// is 1.0 (a product by 1.0 changes no bit). `compat` refuses costs.
//
// Memory per padded cell, reused across queries: one byte of grid, one status
// byte (query epoch, state, parent direction) and one g (a double; an exact
// int32 in the first half of that slot when every step costs 1). The status
// bytes are what the search reads for every neighbour (fresh? closed?), so
// they are kept dense: 64 cells per cache line instead of 4 for a 16-byte
// node. g is read only for free cells that are not closed. Both pools are
// zero-filled on demand (calloc), so a search pays, in time and resident
// memory, only for the pages of cells it generates. A finished Searcher
// leaves its pools in a bounded process-wide cache (see
// set_pool_cache_limit) for the next Searcher on a map of the same shape.
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mmp/block_labels.hpp"
#include "mmp/cell_costs.hpp"
#include "mmp/compat.hpp"
#include "mmp/grid.hpp"
#include "mmp/method_defaults.hpp"

namespace mmp {

// Auto stands for the tightest admissible heuristic of the move rule where
// the counts need not be the paper's, else Euclidean (resolve_heuristic).
enum class Heuristic { Euclidean, Octile, Manhattan, Auto };
enum class Diagonal { Always, NoCornerCut, Never };
// Decay (method_defaults.hpp): how the waypoint term's weight falls as targets
// are reached (see waypoint_weights). PerSwitch is the paper's alpha^k and the default.

Heuristic parse_heuristic(const std::string& name);  // throws InputError
Diagonal parse_diagonal(const std::string& name);    // throws InputError
Decay parse_decay(const std::string& name);          // throws InputError
const char* to_string(Heuristic h);
const char* to_string(Diagonal d);
const char* to_string(Decay d);

// The heuristic a search uses for `h`: `h` itself unless it is Auto; Auto is
// Euclidean under the paper's rules (`paper_rules`: reference mode or compat
// llm-astar, whose counts the published code's Euclidean h gives), else the
// move rule's tightest admissible heuristic: Manhattan under Never (4-connected),
// octile under Always and NoCornerCut. Both terms of f use it (design.md 5.1).
Heuristic resolve_heuristic(Heuristic h, Diagonal d, bool paper_rules);

// A flag another thread sets to stop the searches that were given it
// (SearchOptions::cancel). Once cancelled it stays cancelled: a search given
// a cancelled token stops at its first poll. Thread-safe.
class CancelToken {
 public:
  void cancel() { flag_.store(true, std::memory_order_relaxed); }
  bool cancelled() const { return flag_.load(std::memory_order_relaxed); }

 private:
  std::atomic<bool> flag_{false};
};

// Why a search stopped before it ended (SearchResult::stopped).
enum class Stop { None, Operations, Time, Cancelled };
const char* to_string(Stop s);  // "", "operations", "time", "cancelled"

// The search's bounds are polled every kPollOperations operations (and at the
// first): the hot loop pays one compare per pop, the clock is read only there.
// max_operations is exact (the search stops before the pop past it); a time
// limit or a cancel is seen within kPollOperations pops.
inline constexpr std::int64_t kPollOperations = 1024;

struct SearchOptions {
  // A waypoint list with no alpha given is the paper's MMP-A* (method_defaults.hpp);
  // alpha = 1 is LLM-A*. No waypoints: A*, whatever alpha says.
  double alpha = kMmpAstarAlpha;  // decay factor, in (0, 1]
  Decay decay = kMmpAstarDecay;   // how alpha is applied as waypoints are reached
  // Auto (the default): the paper's rules, so Euclidean, unless apply_mode("fast")'s
  // bundle (prefer_larger_g and skip_stale) is set with compat off (resolve_heuristic).
  Heuristic heuristic = Heuristic::Auto;
  Diagonal diagonal = Diagonal::Always;
  double weight = 1.0;  // w >= 1 on the goal term (weighted A*)
  // Beyond reference mode (off by default; reported separately):
  bool prefer_larger_g = false;      // f ties go to the larger g (compared in single
                                     // precision), then to the smaller y, then x
  bool skip_stale = false;           // stale pops are neither counted nor re-scanned
  bool switch_on_free_only = false;  // only a collision-free generation advances the target
  bool admissible_finish = false;    // no waypoint term once the target is the goal
  bool record_sets = false;          // fill closed_cells / open_cells
  // Compat::LlmAstar (compat.hpp): the search of the published LLM-A* (also
  // for MMP-A*). The waypoints are taken as given, none dropped (filter them
  // first with llm_astar_waypoints), and with none the goal stays the target:
  // f = g + 2h. Plain A* is searched with Compat::Off in either mode, as the
  // published A* is a class of its own with f = g + h.
  Compat compat = Compat::Off;
  // Restrict the search to these cells first, falling back to the full map
  // when the goal is not reached in them (the header comment). None: the
  // whole map, as always.
  std::shared_ptr<const Corridor> corridor;
  // Bounds (Nav2's max_iterations / max_planning_time): a search that reaches
  // one stops with found = false, SearchResult::stopped saying which, and the
  // counts so far. The corridor's fallback search shares them (the query's
  // operations and time in all). 0: no bound.
  std::int64_t max_operations = 0;  // >= 0; stops with operations == max_operations
  double time_limit = 0.0;          // seconds, >= 0 (finite)
  // Set from another thread to stop the search (null: none).
  std::shared_ptr<const CancelToken> cancel;
  // Travel costs for this search, made for the map's shape; null: the
  // grid's own (Grid::costs()), if any (the header comment).
  std::shared_ptr<const CellCosts> costs;
};

// The heuristic these options search with: the paper's rules unless the fast
// bundle (prefer_larger_g and skip_stale, apply_mode("fast")) is set with compat off.
Heuristic resolve_heuristic(const SearchOptions& options);

// The weight of the waypoint term, alpha^e_k, while targets[k + 1] is the
// current target (k = 0 .. n, n = targets.size() - 2 waypoints; k = n is the
// goal leg), for a target list [start, w_1 .. w_n, goal]:
//   PerSwitch   e_k = k               (the paper: each waypoint reached decays by alpha)
//   Normalised  e_k = k / n           (the whole list decays by alpha, however many waypoints)
//   Progress    e_k = |t_0 .. t_k| / |t_0 .. t_n+1|  (the share of the guide polyline's
//               Euclidean length already passed; k / n if that length is 0)
// Every weight is in (0, 1], w_0 = 1, and the goal leg keeps alpha^e_n:
// alpha^n, alpha and at least alpha respectively (docs/benchmarks.md).
std::vector<double> waypoint_weights(Decay decay, double alpha, const std::vector<Cell>& targets);

// Search modes: one name for a bundle of the options above. "reference"
// (the SearchOptions defaults: the paper's rules and counts) clears
// prefer_larger_g and skip_stale; "fast" sets both (the classical deep-ties
// rule: same path cost for A*, far fewer expansions where f ties abound,
// counts no longer comparable with the paper's). The struct's defaults are
// reference mode; the Python library and mmp_plan default to fast
// (kDefaultMode). Throws InputError for another name.
void apply_mode(const std::string& name, SearchOptions& options);
inline constexpr const char* kDefaultMode = "fast";

struct TargetSwitch {
  std::int64_t operation = 0;  // operations counted when the switch happened
  Cell expanded;               // node being expanded
  Cell reached;                // the waypoint generated
  std::int32_t k = 0;          // decay step after the switch
};

struct SearchResult {
  bool found = false;
  std::vector<Cell> path;                // start .. goal, empty when not found
  double length = 0.0;                   // Euclidean length of the path
  double cost = 0.0;                     // sum over its moves of step length x entered cell's cost (== length
                                         // without costs)
  std::int64_t operations = 0;           // heap pops, stale ones included (paper's "operation")
  std::int64_t storage = 0;              // start + distinct generated cells (paper's "storage")
  std::int64_t expansions = 0;           // distinct closed cells (the goal included when found)
  std::int64_t peak_open = 0;            // most distinct cells open at once
  std::int64_t target_switches = 0;      // = final decay step k
  std::int64_t rekeys = 0;               // OPEN entries rewritten at target switches (not in operations)
  bool corridor = false;                 // a corridor restricted the (first) search
  bool corridor_fallback = false;        // the goal was not reached in it: the full map was searched too
  std::int64_t corridor_operations = 0;  // operations of the corridor search alone (in operations)
  std::int64_t corridor_refused = 0;     // generations the corridor refused (a cell may count again)
  std::vector<Cell> waypoints;           // the target list used: start, waypoints, goal
  std::vector<Cell> dropped_waypoints;   // given waypoints on blocked cells (compat: the filter's)
  Stop stopped = Stop::None;             // a bound or a cancel stopped it (found is then false)
  std::vector<TargetSwitch> switches;
  std::vector<Cell> closed_cells;  // record_sets only
  std::vector<Cell> open_cells;    // record_sets only
  double wall_time_s = 0.0;
  // The heuristic searched with (SearchOptions' Auto resolved: resolve_heuristic).
  Heuristic heuristic = Heuristic::Euclidean;
};

// The per-cell memory of searches on one map shape (src/internal/mmp/search_pools.hpp).
struct SearchPools;

// The cache of pools left by finished Searchers. A new Searcher takes the
// most recent pools of its map's shape (padded size and stride) and goes on
// from their epoch, so repeated searches on same-sized maps skip the page
// faults of fresh memory (docs/benchmarks.md: a corner-to-corner call on the
// 4096^2 random map, 57 ms on fresh pools, 49 ms on cached). The cache keeps at most `bytes`
// of pool capacity (9 bytes a padded cell), dropping the oldest pools first;
// 0 frees everything and keeps nothing. Thread-safe. Returns the previous
// limit; the default is kDefaultPoolCacheBytes.
inline constexpr std::size_t kDefaultPoolCacheBytes = std::size_t{512} << 20;
std::size_t set_pool_cache_limit(std::size_t bytes);
std::size_t pool_cache_bytes();  // capacity held by the cache now

// Reusable search over one grid (keeps its status and g pools between
// queries, and leaves them to the pool cache when destroyed).
// Not thread-safe: use one Searcher per thread (cancel() excepted).
// Lifetime: a Searcher holds a reference to its Grid, not a copy (a copy of a
// 4096^2 map per Searcher would cost what the pools save). The Grid must
// outlive the Searcher and stay in place: cells may be set or cleared between
// searches, but the Grid must not be destroyed, moved from or assigned
// another size. search() checks this (the grid's size and cell storage
// against those seen at construction, O(1)) and throws std::logic_error
// rather than read a moved or replaced map; a destroyed Grid cannot be
// detected this way, but ASan (MMP_SANITIZE) reports it as a use after free
// or scope. The Python Searcher keeps its Grid alive (keep_alive).
class Searcher {
 public:
  explicit Searcher(const Grid& grid);
  ~Searcher();
  Searcher(const Searcher&) = delete;
  Searcher& operator=(const Searcher&) = delete;
  // Throws InputError for start/goal outside the map or blocked, waypoints
  // outside the map, alpha outside (0, 1], weight < 1, a corridor whose
  // labels are not the map's shape, costs not of the map's shape or with
  // compat (start or goal on a cell costing +inf is blocked).
  SearchResult search(const Cell& start, const Cell& goal, const std::vector<Cell>& waypoints,
                      const SearchOptions& options = {});
  // Stops the search running now on this Searcher (from another thread);
  // stopped = Cancelled. A search that starts later is not affected.
  void cancel() { cancel_.store(true, std::memory_order_relaxed); }

 private:
  // One loop per metric, tie rule, g type (int32 when every step costs 1,
  // else double) and cost rule (kCosts: cell costs read), so none of them is
  // decided per node (search_run.cpp).
  void dispatch(Heuristic heuristic, bool deep, bool unit, const Cell& start, const Cell& goal,
                const SearchOptions& options, SearchResult& out);
  template <class Metric>
  void dispatch_loop(bool deep, bool unit, const Cell& start, const Cell& goal, const SearchOptions& options,
                     SearchResult& out);
  template <class Metric, bool kPreferDeep, class G, bool kCosts>
  void run(const Cell& start, const Cell& goal, const SearchOptions& options, SearchResult& out);
  void begin_query();  // advances the epoch, clearing stale status bytes when it wraps

  // The bounds of the query running now, as run() polls them.
  struct Bounds {
    std::int64_t max_operations = 0;  // 0: none
    bool timed = false;
    std::chrono::steady_clock::time_point deadline{};
    const CancelToken* token = nullptr;
  };
  // Stop::None, or why the search must stop now (operations counted so far).
  Stop poll(std::int64_t operations) const;

  const Grid& grid_;
  // The grid as construction saw it, for search()'s lifetime check.
  const std::uint8_t* grid_cells_;
  std::int32_t grid_width_, grid_height_;
  std::unique_ptr<SearchPools> pools_;  // none until the first query
  Bounds bounds_;
  const CellCosts* costs_ = nullptr;  // of the query running now (null: none)
  std::atomic<bool> cancel_{false};
};

SearchResult search(const Grid& grid, const Cell& start, const Cell& goal, const std::vector<Cell>& waypoints = {},
                    const SearchOptions& options = {});

// The refusals Searcher::search makes before it searches (the same errors),
// for a caller that answers without a search (coarse_route.hpp unreachable_result).
void check_search_input(const Grid& grid, const Cell& start, const Cell& goal, const std::vector<Cell>& waypoints,
                        const SearchOptions& options);

struct QuerySpec {
  Cell start;
  Cell goal;
  std::vector<Cell> waypoints;
};

// Plans every query on `threads` threads (0 = hardware concurrency), one
// Searcher per thread; results in query order. Input errors are rethrown for
// the first failing query.
std::vector<SearchResult> search_batch(const Grid& grid, const std::vector<QuerySpec>& queries,
                                       const SearchOptions& options, unsigned threads = 0);

// Does the straight segment a -> b stay on free cells (supercover of the
// segment: every cell it passes through, corner touches included)?
bool segment_free(const Grid& grid, const Cell& a, const Cell& b);

}  // namespace mmp
