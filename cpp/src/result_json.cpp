#include "mmp/result_json.hpp"

#include <nlohmann/json.hpp>

namespace mmp {

namespace {
nlohmann::ordered_json points(const std::vector<Cell>& cells) {
  auto out = nlohmann::ordered_json::array();
  for (const Cell& c : cells) out.push_back({c.x(), c.y()});
  return out;
}
}  // namespace

std::string to_json(const SearchResult& r, int indent) {
  nlohmann::ordered_json j;
  j["found"] = r.found;
  // A bound or a cancel stopped it ("operations", "time", "cancelled"), else null.
  if (r.stopped == Stop::None) {
    j["stopped"] = nullptr;
  } else {
    j["stopped"] = to_string(r.stopped);
  }
  j["path"] = points(r.path);
  j["length"] = r.length;
  j["cost"] = r.cost;  // == length on a map without costs
  j["operations"] = r.operations;
  j["storage"] = r.storage;
  j["expansions"] = r.expansions;
  j["peak_open"] = r.peak_open;
  j["target_switches"] = r.target_switches;
  j["rekeys"] = r.rekeys;  // beside operations, not in them (search.hpp)
  if (r.corridor) {
    j["corridor_fallback"] = r.corridor_fallback;
    j["corridor_operations"] = r.corridor_operations;
    j["corridor_refused"] = r.corridor_refused;
  }
  j["waypoints"] = points(r.waypoints);
  j["dropped_waypoints"] = points(r.dropped_waypoints);
  auto switches = nlohmann::ordered_json::array();
  for (const TargetSwitch& s : r.switches) {
    switches.push_back({{"operation", s.operation},
                        {"expanded", {s.expanded.x(), s.expanded.y()}},
                        {"reached", {s.reached.x(), s.reached.y()}},
                        {"k", s.k}});
  }
  j["switches"] = switches;
  j["wall_time_s"] = r.wall_time_s;
  return j.dump(indent, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

}  // namespace mmp
