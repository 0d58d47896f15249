// mmp_plan's JSON object, key by key in the order `mmp plan --json` and the
// tests read.
#include "plan_json.hpp"

#include <string>
#include <utility>
#include <vector>

#include "mmp/compat.hpp"
#include "mmp/result_json.hpp"

namespace mmp_plan {
namespace {

using Json = nlohmann::ordered_json;
using Beside = std::vector<std::pair<std::string, Json>>;

// The object with `extra` entries put right after the named keys.
Json with_beside(const Json& in, const Beside& extra) {
  Json out = Json::object();
  for (auto it = in.begin(); it != in.end(); ++it) {
    out[it.key()] = it.value();
    for (const auto& [after, entry] : extra) {
      if (after == it.key()) out[entry.begin().key()] = entry.begin().value();
    }
  }
  return out;
}

// The entries put beside the core's: dropped_reasons, and under a world frame
// path_world, length_world and resolution.
Beside beside_entries(const PlanOutcome& o) {
  // Why each waypoint was dropped, in the words `mmp plan` uses for the same
  // drop (guidance/planner.py PlanResult.to_dict): the search drops a waypoint
  // on a blocked cell; compat's filter decides alone under --compat llm-astar.
  const char* reason = o.options.compat != mmp::Compat::Off ? mmp::kCompatFilterReason : "blocked";
  Json reasons = Json::array();
  for (std::size_t k = 0; k < o.result.dropped_waypoints.size(); ++k) reasons.push_back(reason);
  Beside beside;
  beside.emplace_back("dropped_waypoints", Json{{"dropped_reasons", reasons}});
  if (o.scene.frame) {  // the cell path in metres, cell centres (as `mmp plan --json`)
    Json metres = Json::array();
    for (const mmp::Cell& c : o.result.path) {
      const Eigen::Vector2d w = o.scene.frame->to_world(c, o.scene.name);
      metres.push_back({w.x(), w.y()});
    }
    beside.emplace_back("path", Json{{"path_world", metres}});
    beside.emplace_back("length", Json{{"length_world", o.result.length * o.scene.frame->resolution}});
    beside.emplace_back("length", Json{{"resolution", o.scene.frame->resolution}});
  }
  return beside;
}

// The query and the settings it was searched with.
void add_query(const PlanArgs& a, const PlanOutcome& o, Json& out) {
  const mmp::SearchOptions& options = o.options;
  out["map"] = o.scene.name;
  out["width"] = o.scene.grid.width();
  out["height"] = o.scene.grid.height();
  out["start"] = {o.start.x(), o.start.y()};
  out["goal"] = {o.goal.x(), o.goal.y()};
  out["alpha"] = options.alpha;
  out["decay"] = mmp::to_string(options.decay);
  out["weight"] = options.weight;
  out["heuristic"] = mmp::to_string(o.result.heuristic);
  out["diagonal"] = mmp::to_string(options.diagonal);
  out["compat"] = mmp::to_string(a.compat);
  out["mode"] = a.mode;
  out["max_operations"] = options.max_operations > 0 ? Json(options.max_operations) : nullptr;
  out["time_limit"] = options.time_limit > 0.0 ? Json(options.time_limit) : nullptr;
  if (o.scene.format == "ros") out["unknown"] = mmp::to_string(a.unknown);
}

// --corridor's settings and counts.
void add_corridor(const PlanArgs& a, const PlanOutcome& o, Json& out) {
  out["corridor"] = {{"weight", o.options.weight},
                     {"ring", a.ring},
                     {"block", a.block},
                     {"route_nodes", o.corridor_nodes->route_nodes},
                     {"allowed_nodes", o.corridor_nodes->allowed.size()},
                     {"fallback", o.result.corridor_fallback}};
  out["guide_operations"] = o.corridor_nodes->guide_operations;
  out["guide_build_operations"] = o.build_operations;
}

}  // namespace

Json plan_json(const PlanArgs& a, const PlanOutcome& o) {
  Json out = with_beside(Json::parse(mmp::to_json(o.result)), beside_entries(o));
  add_query(a, o, out);
  if (o.corridor_nodes) add_corridor(a, o, out);
  if (o.optimal_length) out["optimal_length"] = *o.optimal_length;
  if (a.robot.costed()) {
    out["clearance"] = o.clearance ? Json(*o.clearance) : Json(nullptr);
    if (!o.no_path.empty()) out["reason"] = o.no_path;
  }
  return out;
}

}  // namespace mmp_plan
