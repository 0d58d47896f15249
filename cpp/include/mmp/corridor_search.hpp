#pragma once
// One block-corridor query in one call (docs/design.md section 5.8): the
// coarse route and its rings (coarse_route.hpp block_corridor), the
// corridor's labels (make_corridor over the abstraction's own labels) and
// the corridor-restricted search with its full-map fallback, or no search
// when the route is missing (unreachable_result). The counts are those of
// the two calls the coarse guide and the search made before (identical,
// tests/core/test_corridor_search.py); what the single call saves is the
// caller's overhead between them (docs/benchmarks.md, "Corridor in wall
// time").
//
// CorridorSearcher keeps the options and a Searcher (its pools) for many
// queries on one map; the abstraction is the Grid's (BlockAbstractionCache),
// asked for per query, so a write to the grid between queries is seen (the
// cache rebuilds a stale abstraction) and an unwritten grid costs a lookup.
// The abstraction's move rule is the search's, so a missing route means no
// path under the search's rule.
#include <cstdint>

#include "mmp/block_abstraction.hpp"
#include "mmp/grid.hpp"
#include "mmp/method_defaults.hpp"
#include "mmp/search.hpp"

namespace mmp {

struct CorridorSpec {
  std::int64_t ring = kCorridorRing;    // 0..kMaxCorridorRing
  std::int64_t block = kCorridorBlock;  // 1..kMaxCorridorBlock
  std::int64_t rep_clearance = 0;       // the abstraction's (0..kMaxRepClearance)
};

// A SearchResult with the guide's part of the query beside it.
struct CorridorSearchResult : SearchResult {
  std::int64_t guide_operations = 0;        // route pops + ring work (block_corridor)
  std::int64_t guide_build_operations = 0;  // the abstraction's build, the map's (paid once per map)
  std::int64_t route_nodes = 0;             // the coarse route's nodes, 0: none (not found, not searched)
  std::int64_t corridor_nodes = 0;          // the corridor's nodes (route and rings)
  std::int64_t node_count = 0;              // the abstraction's nodes
  double guide_seconds = 0.0;               // abstraction lookup, route, rings and corridor labels
  double search_seconds = 0.0;              // the search and its fallback; 0 when not searched
};

class CorridorSearcher {
 public:
  // Throws InputError for a spec out of range, options that carry a corridor
  // already, travel costs (options' or the grid's: the coarse route counts
  // steps), or a map whose abstraction is not built yet and would need more
  // memory than is available (check_abstraction_memory).
  CorridorSearcher(const Grid& grid, const CorridorSpec& spec, const SearchOptions& options);
  // Throws InputError as Searcher::search does for start and goal.
  CorridorSearchResult search(const Cell& start, const Cell& goal);
  void cancel() { searcher_.cancel(); }
  const CorridorSpec& spec() const { return spec_; }

 private:
  const Grid& grid_;
  CorridorSpec spec_;
  BlockAbstractionParams params_;
  SearchOptions options_;
  Searcher searcher_;
};

}  // namespace mmp
