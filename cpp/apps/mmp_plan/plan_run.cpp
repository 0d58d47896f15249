// mmp_plan's query, from the flags to the search's result.
#include "plan_run.hpp"

#include <cmath>
#include <memory>
#include <utility>
#include <vector>

#include "mmp/block_abstraction.hpp"
#include "mmp/compat.hpp"
#include "mmp/errors.hpp"
#include "mmp/map_frame.hpp"
#include "mmp/ros_map.hpp"
#include "plan_costs.hpp"

namespace mmp_plan {
namespace {

// The scene the query is in (--map-index, --query-index); `query` gets the
// query's index in it.
mmp::Scene load_scene(const PlanArgs& a, std::size_t& query) {
  std::vector<mmp::Scene> scenes = mmp::load_maps(a.map_path, a.compat, a.unknown);
  std::vector<std::size_t> query_counts;
  for (const mmp::Scene& s : scenes) query_counts.push_back(s.queries.size());
  const mmp::QueryLocation at = mmp::locate_query(query_counts, a.map_index, a.query_index, a.map_path);
  query = at.query;
  return std::move(scenes[at.scene]);
}

// The map's own move rule (io.hpp format_diagonal): no-corner-cut for MovingAI and ROS maps;
// --heuristic auto by the mode's name, as the Python library resolves it (not by
// the tie flags: --mode reference --skip-stale keeps the paper's Euclidean h).
void settle_moves(const PlanArgs& a, const mmp::Scene& scene, mmp::SearchOptions& options) {
  if (!a.diagonal_given) options.diagonal = mmp::format_diagonal(scene.format);
  options.heuristic = mmp::resolve_heuristic(options.heuristic, options.diagonal,
                                             a.mode == "reference" || a.compat != mmp::Compat::Off);
}

// A map with no free cell: say so, rather than blame the start (maps.py
// `fully_blocked_message`, word for word).
void check_not_fully_blocked(const mmp::Scene& scene, const std::string& path, mmp::UnknownRule unknown) {
  const mmp::Grid& g = scene.grid;
  for (std::int32_t y = 0; y < g.height(); ++y) {
    for (std::int32_t x = 0; x < g.width(); ++x) {
      if (!g.blocked(x, y)) return;
    }
  }
  std::string hint;  // when some cells are unknown (free under --unknown free): this error path may read twice
  if (scene.format == "ros" && unknown == mmp::UnknownRule::Blocked) {
    const mmp::Grid open = mmp::load_ros_map(path, mmp::UnknownRule::Free).grid;
    for (std::int32_t y = 0; y < open.height() && hint.empty(); ++y) {
      for (std::int32_t x = 0; x < open.width() && hint.empty(); ++x) {
        if (!open.blocked(x, y)) hint = " (unknown cells are blocked: --unknown free)";
      }
    }
  }
  throw mmp::InputError(path + ": the map is fully blocked (all " + std::to_string(g.width()) + " x " +
                        std::to_string(g.height()) + " cells)" + hint);
}

// --start/--goal/--waypoints with --frame world: "X,Y" in metres (the core's
// parse_world_point, which `mmp plan` calls too), mapped to the cell holding
// them (map_frame.hpp); a point outside the map is a one-line error naming
// the flag.
mmp::Cell world_cell(const mmp::Scene& scene, const std::string& text, const std::string& flag) {
  const Eigen::Vector2d point = mmp::parse_world_point(text, flag);
  try {
    return scene.frame->to_cell(point, scene.name);
  } catch (const mmp::InputError& e) {
    throw mmp::InputError(flag + " " + text + ": " + e.what());
  }
}

// --start or --goal as given, else the query's own.
mmp::Cell endpoint(const PlanArgs& a, const mmp::Scene& scene, const std::string& text, const char* flag,
                   const mmp::Cell* own) {
  if (text.empty()) return *own;  // plan() checked that the query exists
  return a.world ? world_cell(scene, text, flag) : mmp::parse_point(text, flag);
}

std::vector<mmp::Cell> waypoints_of(const PlanArgs& a, const mmp::Scene& scene) {
  if (!a.world) return mmp::parse_points(a.waypoints_text, "--waypoints");
  std::vector<mmp::Cell> waypoints;
  if (a.waypoints_text.empty()) return waypoints;
  std::size_t begin = 0;  // as `mmp plan`: every ';'-separated part is a point
  while (true) {
    const std::size_t semi = a.waypoints_text.find(';', begin);
    waypoints.push_back(world_cell(
        scene, a.waypoints_text.substr(begin, semi == std::string::npos ? semi : semi - begin), "--waypoints"));
    if (semi == std::string::npos) break;
    begin = semi + 1;
  }
  return waypoints;
}

// "blocked" alone would hide the fix: say the cell was unknown in the image.
void check_known_endpoints(const PlanArgs& a, const PlanOutcome& o) {
  for (const auto& [cell, what] : {std::pair{o.start, "start"}, std::pair{o.goal, "goal"}}) {
    if (a.unknown == mmp::UnknownRule::Blocked && o.scene.cell_unknown(cell)) {
      throw mmp::InputError(std::string(what) + " (" + std::to_string(cell.x()) + ", " + std::to_string(cell.y()) +
                            ") is on an unknown cell of " + o.scene.name +
                            " (unknown cells are blocked unless --unknown free)");
    }
  }
}

// The block corridor (design.md section 5.8), as `mmp plan --method corridor:W/ringN/blockB`
// builds it: the coarse guide's abstraction of the map (rep_clearance 0, the search's
// diagonal rule; under robot costs, of the cells the robot can enter) and the core's
// corridor of the query (coarse_route.hpp).
void build_corridor(const PlanArgs& a, PlanOutcome& o) {
  mmp::BlockAbstractionParams params;
  params.block = a.block;
  params.diagonal = o.options.diagonal;
  params.rep_clearance = 0;
  // The coarse guide's memory guard (block_abstraction.hpp), before the build.
  mmp::check_abstraction_memory(o.scene.grid.width(), o.scene.grid.height(), a.block, mmp::available_memory());
  const auto abstraction = mmp::block_abstraction_of(o.scene.grid, params, o.options.costs);
  o.corridor_nodes = mmp::block_corridor(*abstraction, o.start, o.goal, a.ring);
  o.build_operations = abstraction->build_operations();
  const std::vector<std::int64_t> allowed(o.corridor_nodes->allowed.begin(), o.corridor_nodes->allowed.end());
  o.options.corridor = std::make_shared<const mmp::Corridor>(mmp::make_corridor(abstraction->labels(), allowed));
}

// The search, its compat drops, and under robot costs the clearance and why no path.
void search(const PlanArgs& a, std::vector<mmp::Cell> waypoints, PlanOutcome& o) {
  std::vector<mmp::Cell> compat_dropped;
  if (a.compat == mmp::Compat::LlmAstar && a.waypoints_given) {
    mmp::CompatWaypoints f =
        mmp::llm_astar_waypoints(o.scene.grid, o.scene.horizontal, o.scene.vertical, o.start, o.goal, waypoints);
    waypoints = std::move(f.waypoints);
    compat_dropped = std::move(f.dropped);
    o.options.compat = a.compat;
  }
  if (a.corridor) build_corridor(a, o);
  // No coarse route: start and goal are in different components, answered without a search.
  o.result = o.corridor_nodes && o.corridor_nodes->route_nodes == 0
                 ? mmp::unreachable_result(o.scene.grid, o.start, o.goal, o.options)
                 : mmp::search(o.scene.grid, o.start, o.goal, waypoints, o.options);
  if (o.options.compat != mmp::Compat::Off) o.result.dropped_waypoints = compat_dropped;
  if (!a.robot.costed()) return;
  o.clearance = path_clearance(o.scene.grid, o.result.path, cell_size(o.scene));
  if (!o.result.found && o.result.stopped == mmp::Stop::None) {
    o.no_path = no_path_reason(a.robot, o.scene.grid, o.start, o.goal, o.options.diagonal, o.scene.frame.has_value());
  }
}

}  // namespace

PlanOutcome plan(const PlanArgs& a) {
  PlanOutcome o;
  std::size_t query_i = 0;
  o.scene = load_scene(a, query_i);
  o.options = a.options;
  settle_moves(a, o.scene, o.options);
  check_not_fully_blocked(o.scene, a.map_path, a.unknown);
  const bool have_query = query_i < o.scene.queries.size();
  if ((a.start_text.empty() || a.goal_text.empty()) && !have_query) {
    throw mmp::InputError(a.map_path + " has no query: give --start X,Y and --goal X,Y");
  }
  if (a.world && !o.scene.frame) {
    throw mmp::InputError("--frame world: " + a.map_path +
                          " has no world frame (only a ROS map YAML with resolution and origin has one)");
  }
  const mmp::Query* own = have_query ? &o.scene.queries[query_i] : nullptr;
  o.start = endpoint(a, o.scene, a.start_text, "--start", own ? &own->start : nullptr);
  o.goal = endpoint(a, o.scene, a.goal_text, "--goal", own ? &own->goal : nullptr);
  std::vector<mmp::Cell> waypoints = waypoints_of(a, o.scene);
  check_known_endpoints(a, o);
  if (a.robot.costed()) add_robot_costs(a.robot, o.scene, a.unknown, o.start, o.goal, o.options);
  search(a, std::move(waypoints), o);
  if (own && a.start_text.empty() && a.goal_text.empty() && !std::isnan(own->optimal_length)) {
    o.optimal_length = own->optimal_length;
  }
  return o;
}

}  // namespace mmp_plan
