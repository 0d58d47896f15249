// mmp_plan's query: the map loaded, the query and its points resolved, the
// costs and the corridor built, and the search run (docs/design.md section 9).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "mmp/coarse_route.hpp"
#include "mmp/io.hpp"
#include "mmp/search.hpp"
#include "plan_args.hpp"

namespace mmp_plan {

// What the JSON reports: the scene searched, the query as searched and its result.
struct PlanOutcome {
  mmp::Scene scene;
  mmp::Cell start, goal;
  mmp::SearchOptions options;  // as searched: the map's diagonal rule, the resolved heuristic
  mmp::SearchResult result;
  std::optional<mmp::BlockCorridor> corridor_nodes;  // under --corridor
  std::int64_t build_operations = 0;                 // the corridor's abstraction build
  std::optional<double> optimal_length;              // the file's, for its own query
  std::optional<double> clearance;                   // under robot costs: the path's (none: null)
  std::string no_path;                               // why a robot has no path where the occupancy map has one
};

// Throws mmp::InputError for a map, query or point that cannot be searched.
PlanOutcome plan(const PlanArgs& a);

}  // namespace mmp_plan
