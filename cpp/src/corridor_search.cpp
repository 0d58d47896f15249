#include "mmp/corridor_search.hpp"

#include <chrono>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "mmp/coarse_route.hpp"
#include "mmp/errors.hpp"

namespace mmp {

namespace {

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void check_range(const char* what, std::int64_t v, std::int64_t lo, std::int64_t hi) {
  if (v < lo || v > hi) {
    throw InputError(std::string("corridor ") + what + " must be an integer in " + std::to_string(lo) + ".." +
                     std::to_string(hi) + ", got " + std::to_string(v));
  }
}

// The coarse route counts steps: with travel costs it could leave the cheap
// way round out of the corridor. Checked per query too: costs may be set on
// the grid after the searcher was made.
void check_no_costs(const Grid& grid, const SearchOptions& options) {
  if (options.costs || grid.costs()) {
    throw InputError("a corridor search takes no travel costs (its coarse route counts steps)");
  }
}

}  // namespace

CorridorSearcher::CorridorSearcher(const Grid& grid, const CorridorSpec& spec, const SearchOptions& options)
    : grid_(grid), spec_(spec), options_(options), searcher_(grid) {
  check_range("ring", spec.ring, 0, kMaxCorridorRing);
  check_range("block", spec.block, 1, kMaxCorridorBlock);
  check_range("rep_clearance", spec.rep_clearance, 0, BlockAbstraction::kMaxRepClearance);
  if (options.corridor) throw InputError("a corridor search takes its corridor from its spec, not from labels");
  check_no_costs(grid, options);
  params_.block = spec.block;
  params_.diagonal = options.diagonal;
  params_.rep_clearance = spec.rep_clearance;
  // The coarse guide's memory guard, before the map's first build (reading
  // the memory available costs more than a small map's query).
  if (!grid.abstractions().holds(params_)) {
    check_abstraction_memory(grid.width(), grid.height(), spec.block, available_memory());
  }
}

CorridorSearchResult CorridorSearcher::search(const Cell& start, const Cell& goal) {
  check_search_input(grid_, start, goal, {}, options_);  // the search's refusals, before any work
  check_no_costs(grid_, options_);
  const auto t0 = std::chrono::steady_clock::now();
  const std::shared_ptr<const BlockAbstraction> a = block_abstraction_of(grid_, params_);
  const BlockCorridor nodes = block_corridor(*a, start, goal, spec_.ring);
  CorridorSearchResult out;
  if (nodes.route_nodes == 0) {
    // No route: no path under the search's rule (the abstraction's), answered unsearched.
    static_cast<SearchResult&>(out) = unreachable_result(grid_, start, goal, options_);
  } else {
    SearchOptions options = options_;
    const std::vector<std::int64_t> allowed(nodes.allowed.begin(), nodes.allowed.end());
    options.corridor = std::make_shared<const Corridor>(make_corridor(a->labels(), allowed));
    out.guide_seconds = since(t0);
    const auto t1 = std::chrono::steady_clock::now();
    static_cast<SearchResult&>(out) = searcher_.search(start, goal, {}, options);
    out.search_seconds = since(t1);
  }
  if (nodes.route_nodes == 0) out.guide_seconds = since(t0);
  out.guide_operations = nodes.guide_operations;
  out.guide_build_operations = a->build_operations();
  out.route_nodes = nodes.route_nodes;
  out.corridor_nodes = static_cast<std::int64_t>(nodes.allowed.size());
  out.node_count = a->node_count();
  return out;
}

}  // namespace mmp
