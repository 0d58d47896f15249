#pragma once
// The (block, component) abstraction of one Grid: what the offline coarse
// guide (python/mmp_astar/guidance/offline/coarse.py, docs/design.md section
// 8.5) and the block corridor (section 5.8) read. Built once per map and
// shared by every query on it: Grid keeps the built abstractions keyed by
// their parameters (BlockAbstractionCache, released with the grid).
//
// The rules (the independent oracle is tests/support/reference_coarse.py; the two
// agree exactly, tests/native/test_coarse_build.py):
//  - blocked cells: the grid's, and with travel costs (CellCosts) also the
//    cells they block (+inf: inside a robot's radius, a costmap's lethal and
//    inscribed cells), so the abstraction joins what the robot can reach;
//    its finite costs play no part;
//  - nodes: the map is cut into block x block blocks (the last row and column
//    of blocks may be smaller); the free cells of one block split into the
//    components of the moves of the diagonal rule that stay inside the block.
//    Node ids 0..n-1 are numbered in the row-major order of each component's
//    first cell. labels: per cell its node id, -1 on blocked cells (a
//    BlockLabels, so a corridor search reads them without a copy);
//  - gap: per cell the free cells to the nearest wall in Chebyshev distance
//    (the map edge is a wall), capped at gap_cap = max(rep_clearance, 1); -1
//    on blocked cells;
//  - edges (lo < hi): two nodes are joined exactly when a free cell of one has
//    a legal move (the search's rule: no-corner-cut needs both orthogonal
//    cells free) to a free cell of the other; sorted by (lo, hi). Each edge's
//    portal is one of its crossings (cell in lo, cell in hi): the largest
//    min(gap) of its two cells, then the smallest squared distance of the
//    crossing's midpoint from the mean of all its crossings' midpoints
//    (doubles, as the oracle computes them), then smaller y_hi, x_hi, y_lo, x_lo;
//  - representatives: per node the cell with the largest min(gap,
//    rep_clearance), then the smallest squared distance to the component's
//    centroid, then smaller y, then smaller x;
//  - adjacency: CSR, each node's neighbours sorted ascending;
//  - build_operations = cells_labelled (free cells) + edges: the work as a
//    search counts it (a flood fill pops each free cell once; one per edge).
// Memory: 4 bytes a padded cell of labels and 1 of gap are kept; the build
// adds 1 byte a cell (row distances), 1 more with costs (the cells' codes
// with the costs' blocked cells) and per-block-row temporaries.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>
#include <vector>

#include "mmp/cell_costs.hpp"
#include "mmp/grid.hpp"
#include "mmp/search.hpp"

namespace mmp {

// Working memory of one search over an abstraction's nodes (the coarse
// route, the corridor's rings): flat arrays indexed by node id, reused from
// query to query. A node's mark says what this query knows of it: mark ==
// epoch: given a g (open), epoch + 1: closed, anything else: not seen yet;
// each query moves the epoch on by 2, so nothing is cleared between queries
// (the arrays are zeroed once, and again only when the epoch wraps).
struct NodeScratch {
  std::vector<std::uint32_t> mark;
  std::vector<double> g;
  std::vector<std::int32_t> parent;
  std::vector<std::int32_t> list;  // the corridor's frontier and the nodes it added
  std::uint32_t epoch = 0;
  // Makes room for n nodes and starts a new query: every node unseen.
  void begin(std::size_t n);
};

struct BlockAbstractionParams {
  std::int64_t block = 6;                // block side in cells, >= 1
  Diagonal diagonal = Diagonal::Always;  // the search's move rule
  std::int64_t rep_clearance = 0;        // 0..kMaxRepClearance
};

class BlockAbstraction {
 public:
  static constexpr std::int64_t kMaxRepClearance = 100;  // gap values fit int8

  // Builds the abstraction of `grid`'s cells now, those `costs` blocks
  // (if given) blocked too. Throws InputError for a block < 1, a
  // rep_clearance outside 0..kMaxRepClearance or costs of another shape.
  BlockAbstraction(const Grid& grid, const BlockAbstractionParams& params, const CellCosts* costs = nullptr);

  const BlockAbstractionParams& params() const { return params_; }
  // The costs it was built with (identity only, for its cache's key), or null.
  const CellCosts* costs_key() const { return costs_key_; }
  std::int32_t width() const { return width_; }
  std::int32_t height() const { return height_; }
  std::int32_t gap_cap() const { return gap_cap_; }
  std::int32_t node_count() const { return node_count_; }
  std::int64_t edge_count() const { return static_cast<std::int64_t>(edge_lo_.size()); }
  std::int64_t cells_labelled() const { return cells_labelled_; }
  std::int64_t build_operations() const { return cells_labelled_ + edge_count(); }

  // Node id of cell (x, y), -1 on a blocked cell; the corridor's labels.
  const std::shared_ptr<const BlockLabels>& labels() const { return labels_; }
  // Row-major width x height, -1 on blocked cells.
  const std::vector<std::int8_t>& gap() const { return gap_; }
  // Edge i joins edge_lo()[i] < edge_hi()[i]; portals()[4 i .. 4 i + 3] =
  // (x_lo, y_lo, x_hi, y_hi).
  const std::vector<std::int32_t>& edge_lo() const { return edge_lo_; }
  const std::vector<std::int32_t>& edge_hi() const { return edge_hi_; }
  const std::vector<std::int32_t>& portals() const { return portals_; }
  // Neighbours of u: adj_targets()[adj_offsets()[u] .. adj_offsets()[u + 1]).
  const std::vector<std::int64_t>& adj_offsets() const { return adj_offsets_; }
  const std::vector<std::int32_t>& adj_targets() const { return adj_targets_; }
  // reps()[2 i], reps()[2 i + 1] = (x, y) of node i's representative.
  const std::vector<std::int32_t>& reps() const { return reps_; }

  // The index of edge (lo, hi), lo < hi, or -1 if there is none.
  std::int64_t find_edge(std::int64_t lo, std::int64_t hi) const;
  // Whether this was built from cells blocked exactly where `grid`'s are
  // (with `costs`: or costs block them; the labels say which cells were
  // blocked): one pass over the cells.
  bool matches(const Grid& grid, const CellCosts* costs = nullptr) const;
  // Bytes held (for the memory figures; the node scratches not included:
  // 20 bytes a node each, one per caller that ran at the same time).
  std::size_t held_bytes() const;

  // A node scratch for one query, returned to this abstraction's pool when
  // the lease goes: concurrent callers (search_batch's threads, the bench's
  // workers sharing a map) each take their own, so the queries never share
  // one; sequential ones reuse the same arrays. Freed with the abstraction.
  class ScratchLease {
   public:
    ScratchLease(const BlockAbstraction& owner, std::unique_ptr<NodeScratch> scratch)
        : owner_(owner), scratch_(std::move(scratch)) {}
    ScratchLease(const ScratchLease&) = delete;
    ScratchLease& operator=(const ScratchLease&) = delete;
    ~ScratchLease();
    NodeScratch& operator*() const { return *scratch_; }
    NodeScratch* operator->() const { return scratch_.get(); }

   private:
    const BlockAbstraction& owner_;
    std::unique_ptr<NodeScratch> scratch_;
  };
  ScratchLease scratch() const;

 private:
  // `cells`: the padded cell codes (Grid::padded's layout) the abstraction is of.
  void label_cells(const std::uint8_t* cells, std::int32_t block);
  void gap_cells(const std::uint8_t* cells);
  void find_edges(const std::uint8_t* cells, std::int32_t block);
  std::int64_t index(std::int32_t x, std::int32_t y) const {
    return (std::int64_t{y} + 1) * (std::int64_t{width_} + 2) + x + 1;
  }
  void build_adjacency();
  void find_reps(std::int32_t block);

  BlockAbstractionParams params_;
  const CellCosts* costs_key_ = nullptr;
  std::int32_t width_ = 0, height_ = 0, gap_cap_ = 1, node_count_ = 0;
  std::int64_t cells_labelled_ = 0;
  std::vector<std::int32_t> label_;  // padded as Grid, moved into labels_ when built
  std::shared_ptr<const BlockLabels> labels_;
  std::vector<std::int32_t> row_first_node_;  // first node id of each block row, + node_count
  std::vector<std::int8_t> gap_;
  std::vector<std::int32_t> edge_lo_, edge_hi_, portals_;
  std::vector<std::int64_t> adj_offsets_;
  std::vector<std::int32_t> adj_targets_;
  std::vector<std::int32_t> reps_;
  mutable std::mutex scratch_mutex_;
  mutable std::vector<std::unique_ptr<NodeScratch>> scratch_pool_;  // the scratches not leased now
};

// A Grid's built abstractions, keyed by their parameters and the travel
// costs they were built with (none, or one CellCosts: Grid::abstractions).
// Thread-safe: each one is built once, by the first caller, while the others
// asking for the same parameters wait; different parameters build in
// parallel. Held until the grid goes or release(). An abstraction whose
// grid was written since it was built (or last checked) is rebuilt on the
// next get when its cells no longer match: get compares the grid's write
// count (Grid::write_count) with the one it checked at, so an unwritten grid
// costs no pass over its cells; while a writable view of the cells is open
// (Grid::open_views: writes through it are not counted until it closes)
// every get checks the cells (BlockAbstraction::matches). An abstraction
// built with costs keeps them alive (its slot holds them), so their address
// names them for as long as the key does; costs are immutable.
class BlockAbstractionCache {
 public:
  std::shared_ptr<const BlockAbstraction> get(const Grid& grid, const BlockAbstractionParams& params,
                                              const std::shared_ptr<const CellCosts>& costs = nullptr);
  std::size_t size() const;  // abstractions held
  // Whether an abstraction of these parameters (and costs) is held (perhaps
  // stale: the next get rebuilds it at the same size), so a caller may skip
  // the build's memory guard.
  bool holds(const BlockAbstractionParams& params, const CellCosts* costs = nullptr) const;
  // Lets go of `which` if this cache holds it (true then): its holders keep
  // it, the next get for its parameters builds again. For a caller that
  // bounds what it keeps (the coarse guide's per-map cache, cache_size).
  bool release(const BlockAbstraction& which);

 private:
  using Key = std::tuple<std::int64_t, int, std::int64_t, const CellCosts*>;
  static Key key_of(const BlockAbstractionParams& p, const CellCosts* costs);
  struct Slot {
    std::mutex build;
    std::shared_ptr<const BlockAbstraction> value;
    std::shared_ptr<const CellCosts> costs;  // what the key's pointer names, kept alive
    std::uint64_t checked_at = 0;            // the grid's write_count when value was last known to match it
  };
  mutable std::mutex mutex_;
  std::map<Key, std::shared_ptr<Slot>> slots_;
};

// grid.abstractions().get(grid, params, costs): the shared abstraction of
// `grid` (with `costs`: of the cells they leave free).
std::shared_ptr<const BlockAbstraction> block_abstraction_of(const Grid& grid, const BlockAbstractionParams& params,
                                                             const std::shared_ptr<const CellCosts>& costs = nullptr);

// The memory guard of a build (the coarse guide and mmp_plan --corridor
// refuse a map by it before any work): the peak bytes a build of a width x
// height map in block x block blocks may take, kept and temporary, per cell
// kAbstractionCellBytes + kAbstractionBlockBytes / block^2: labels, gaps and
// the build's row distances per cell, the nodes, edges and portals per block
// (they shrink with its area). The constants bound, by 17 % or more, every
// peak perf/bench_guide_memory.py measured at 1024^2 and 2048^2, blocks
// 1..16: 187 B/cell at block 1 on an open map (every cell a node, four edges
// each), 15 B/cell at any block on a 4-connected checkerboard (every free
// cell a node, no edge) (docs/benchmarks.md, "Memory per cell"). A build
// with costs takes 1 byte a cell more (its cell codes), still inside them:
// 188 and 16 B/cell.
inline constexpr std::int64_t kAbstractionCellBytes = 18;
inline constexpr std::int64_t kAbstractionBlockBytes = 200;
std::int64_t abstraction_bytes(std::int64_t width, std::int64_t height, std::int64_t block);
// Bytes this process may still take: MemAvailable of /proc/meminfo, or less
// what an address-space limit (ulimit -v) leaves; -1 where neither is known.
std::int64_t available_memory();
// Throws InputError (one line: the bytes needed and allowed) when the build
// would take more than `limit` bytes; a negative limit is none.
void check_abstraction_memory(std::int64_t width, std::int64_t height, std::int64_t block, std::int64_t limit);

}  // namespace mmp
