#pragma once
// Compatibility mode `llm-astar` (docs/design.md section 5): three quirks of the authors'
// published LLM-A* code, reproduced on request so that its operation and
// storage counts can be matched query by query on its own datasets. Off by
// default; a run records which mode it used.
//  1. Zero-length barriers ([y, x, x], [x, y, y]) are absent: that code's
//     obstacle set takes range(start, end) and its segment test never meets a
//     degenerate segment (the loaders: load_maps(path, Compat::LlmAstar)).
//  2. Waypoints are filtered as that code filters them (llm_astar_waypoints).
//  3. With no waypoint left, LLM-A* and MMP-A* keep the goal as the target,
//     f = g + 2h (SearchOptions::compat, the search's target setup).
#include <string>
#include <vector>

#include "mmp/grid.hpp"
#include "mmp/obstacles.hpp"

namespace mmp {

enum class Compat { Off, LlmAstar };

Compat parse_compat(const std::string& name);  // "off" | "llm-astar"; throws InputError
const char* to_string(Compat c);

// The reason given beside each waypoint rule 2 drops (`mmp plan` and
// mmp_plan's dropped_reasons; python/mmp_astar/guidance/planner.py says the same).
inline constexpr const char* kCompatFilterReason = "llm-astar filter";

struct CompatWaypoints {
  std::vector<Cell> waypoints;  // what goes between start and goal in the target list
  std::vector<Cell> dropped;    // given waypoints the filter removed, in order
};

// Rule 2. A waypoint is dropped when it lies in the published obstacle set
// (the cells of each barrier with its end cell excluded, plus any blocked
// cell no barrier accounts for: irregular obstacles, occupancy-only maps) or
// outside the strict interior 1 < x < W-2, 1 < y < H-2. The rest stay as given,
// duplicates and inner copies of start or goal included, so a waypoint on a
// barrier's end cell is a target although the search cannot enter it. The
// published code then puts the start first unless it is already first and the
// goal last unless it is already last; the start or goal already at an end is
// therefore left out here (the search adds both).
CompatWaypoints llm_astar_waypoints(const Grid& grid, const std::vector<Barrier>& horizontal,
                                    const std::vector<Barrier>& vertical, const Cell& start, const Cell& goal,
                                    const std::vector<Cell>& given);

}  // namespace mmp
