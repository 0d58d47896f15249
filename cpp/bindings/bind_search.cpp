// mmp_astar._core: the search's types and entry points (TargetSwitch,
// SearchResult, CancelToken, Searcher, search_grid, search_batch), search
// modes, the pool cache and the map and method constants.
#include "bind.hpp"
#include "convert.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "mmp/limits.hpp"
#include "mmp/method_defaults.hpp"
#include "mmp/result_json.hpp"
#include "mmp/search.hpp"

namespace mmp_bindings {

namespace {

// One search with Python's points converted; the GIL is released while the
// core runs.
mmp::SearchResult search_one(mmp::Searcher& s, const mmp::SearchOptions& opt, const Point& start, const Point& goal,
                             const std::vector<Point>& waypoints) {
  const Cell a = to_cell(start, "start"), b = to_cell(goal, "goal");
  const auto ws = to_cells(waypoints, "waypoint");
  py::gil_scoped_release release;
  return s.search(a, b, ws, opt);
}

}  // namespace

void bind_search_results(py::module_& m) {
  py::class_<mmp::TargetSwitch>(m, "TargetSwitch")
      .def_readonly("operation", &mmp::TargetSwitch::operation)
      .def_property_readonly("expanded", [](const mmp::TargetSwitch& s) { return to_tuple(s.expanded); })
      .def_property_readonly("reached", [](const mmp::TargetSwitch& s) { return to_tuple(s.reached); })
      .def_readonly("k", &mmp::TargetSwitch::k);

  py::class_<mmp::SearchResult>(m, "SearchResult", "The one result type of a search, with its metrics.")
      .def_readonly("found", &mmp::SearchResult::found)
      .def_property_readonly("path", [](const mmp::SearchResult& r) { return to_list(r.path); })
      .def_readonly("length", &mmp::SearchResult::length)
      .def_readonly("cost", &mmp::SearchResult::cost,
                    "Sum over the moves of step length x the entered cell's cost (== length without costs).")
      .def_readonly("operations", &mmp::SearchResult::operations)
      .def_readonly("storage", &mmp::SearchResult::storage)
      .def_readonly("expansions", &mmp::SearchResult::expansions)
      .def_readonly("peak_open", &mmp::SearchResult::peak_open)
      .def_readonly("target_switches", &mmp::SearchResult::target_switches)
      .def_readonly("rekeys", &mmp::SearchResult::rekeys,
                    "OPEN entries rewritten at target switches (eager re-keying; not in operations).")
      .def_readonly("corridor", &mmp::SearchResult::corridor)
      .def_readonly("corridor_fallback", &mmp::SearchResult::corridor_fallback)
      .def_readonly("corridor_operations", &mmp::SearchResult::corridor_operations)
      .def_readonly("corridor_refused", &mmp::SearchResult::corridor_refused,
                    "Generations the corridor refused (0: the corridor search was the full search).")
      .def_property_readonly("waypoints", [](const mmp::SearchResult& r) { return to_list(r.waypoints); })
      .def_property(
          "dropped_waypoints", [](const mmp::SearchResult& r) { return to_list(r.dropped_waypoints); },
          // Compat mode: the search drops nothing, so the Python search() records the filter's drops.
          [](mmp::SearchResult& r, const std::vector<Point>& cells) {
            r.dropped_waypoints = to_cells(cells, "waypoint");
          })
      .def_property_readonly(
          "heuristic", [](const mmp::SearchResult& r) { return std::string(mmp::to_string(r.heuristic)); },
          "The heuristic searched with (auto resolved by the move rule and the mode).")
      .def_readonly("switches", &mmp::SearchResult::switches)
      .def_property_readonly("closed_cells", [](const mmp::SearchResult& r) { return to_list(r.closed_cells); })
      .def_property_readonly("open_cells", [](const mmp::SearchResult& r) { return to_list(r.open_cells); })
      .def_property_readonly("stopped",
                             [](const mmp::SearchResult& r) {
                               // Why a bound or a cancel stopped it: "operations", "time", "cancelled"; None.
                               if (r.stopped == mmp::Stop::None) return py::object(py::none());
                               return py::object(py::str(mmp::to_string(r.stopped)));
                             })
      .def_readonly("wall_time_s", &mmp::SearchResult::wall_time_s)
      .def("to_json", [](const mmp::SearchResult& r) { return mmp::to_json(r); })
      .def("__repr__", [](const mmp::SearchResult& r) {
        return "<SearchResult found=" + std::string(r.found ? "True" : "False") +
               " length=" + std::to_string(r.length) + " operations=" + std::to_string(r.operations) +
               " storage=" + std::to_string(r.storage) + ">";
      });
}

void bind_searcher(py::module_& m) {
  py::class_<mmp::CancelToken, std::shared_ptr<mmp::CancelToken>>(
      m, "CancelToken", "A flag another thread sets to stop the searches given it (cancel=...); stays set.")
      .def(py::init<>())
      .def("cancel", &mmp::CancelToken::cancel, "Stops every search given this token, now or later.")
      .def_property_readonly("cancelled", &mmp::CancelToken::cancelled);

  py::class_<mmp::Searcher> searcher(m, "Searcher", "Reusable search on one grid (keeps the grid alive).");
  searcher.def(py::init<const mmp::Grid&>(), py::arg("grid"), py::keep_alive<1, 2>());
  searcher.def("cancel", &mmp::Searcher::cancel,
               "Stops the search running on this Searcher now (stopped='cancelled'), or the next one if none "
               "runs; callable from another thread.");
  def_with_options(
      searcher, "search",
      [](const mmp::SearchOptions& opt, mmp::Searcher& self, const Point& start, const Point& goal,
         const std::vector<Point>& waypoints) { return search_one(self, opt, start, goal, waypoints); },
      py::arg("start"), py::arg("goal"), py::arg("waypoints") = std::vector<Point>{}, py::kw_only());
}

void bind_search_functions(py::module_& m) {
  def_with_options(
      m, "search_grid",
      [](const mmp::SearchOptions& opt, const mmp::Grid& grid, const Point& start, const Point& goal,
         const std::vector<Point>& waypoints) {
        mmp::Searcher searcher(grid);
        return search_one(searcher, opt, start, goal, waypoints);
      },
      py::arg("grid"), py::arg("start"), py::arg("goal"), py::arg("waypoints") = std::vector<Point>{}, py::kw_only());

  def_with_options(
      m, "search_batch",
      [](const mmp::SearchOptions& opt, const mmp::Grid& grid,
         const std::vector<std::tuple<Point, Point, std::vector<Point>>>& queries, unsigned threads) {
        std::vector<mmp::QuerySpec> specs;
        specs.reserve(queries.size());
        for (const auto& q : queries) {
          specs.push_back({to_cell(std::get<0>(q), "start"), to_cell(std::get<1>(q), "goal"),
                           to_cells(std::get<2>(q), "waypoint")});
        }
        py::gil_scoped_release release;
        return mmp::search_batch(grid, specs, opt, threads);
      },
      py::arg("grid"), py::arg("queries"), py::kw_only(), py::arg("threads") = 0);

  m.def(
      "waypoint_weights",
      [](const std::string& decay, double alpha, const std::vector<Point>& targets) {
        return mmp::waypoint_weights(mmp::parse_decay(decay), alpha, to_cells(targets, "target"));
      },
      py::arg("decay"), py::arg("alpha"), py::arg("targets"),
      "Weights of the waypoint term per decay step k for the target list [start, w_1 .. w_n, goal].");
  m.def(
      "mode_options",
      [](const std::string& name) {
        mmp::SearchOptions o;
        mmp::apply_mode(name, o);
        py::dict out;
        out["prefer_larger_g"] = o.prefer_larger_g;
        out["skip_stale"] = o.skip_stale;
        return out;
      },
      py::arg("name"), "The option keywords a search mode stands for.");
  m.def(
      "resolve_heuristic",
      [](const std::string& heuristic, const std::string& diagonal, bool paper_rules) {
        return std::string(mmp::to_string(
            mmp::resolve_heuristic(mmp::parse_heuristic(heuristic), mmp::parse_diagonal(diagonal), paper_rules)));
      },
      py::arg("heuristic"), py::arg("diagonal"), py::arg("paper_rules"),
      "The heuristic `heuristic` stands for: itself, or for auto Euclidean under the paper's rules "
      "(reference mode, compat), else the move rule's tightest admissible one.");
  m.attr("DEFAULT_MODE") = std::string(mmp::kDefaultMode);
  m.attr("POLL_OPERATIONS") = mmp::kPollOperations;
  m.def("set_pool_cache_limit", &mmp::set_pool_cache_limit, py::arg("nbytes"),
        "Bytes of search pools kept for the next search on a map of the same shape "
        "(0 frees them and keeps none); returns the previous limit.");
  m.def("pool_cache_bytes", &mmp::pool_cache_bytes, "Bytes of search pools the cache holds now.");
  m.attr("DEFAULT_POOL_CACHE_BYTES") = mmp::kDefaultPoolCacheBytes;
  // The map limits (limits.hpp), for checks made before the core sees a map
  // (an image's header, in maps.py): spelled once, here.
  m.attr("MAX_SIDE") = mmp::limits::kMaxSide;
  m.attr("MAX_CELLS") = mmp::limits::kMaxCells;
  m.attr("MAX_YAML_BYTES") = mmp::limits::kMaxYamlBytes;  // a ROS map YAML, checked before reading
  m.attr("MAX_FILE_BYTES") = mmp::limits::kMaxFileBytes;  // any other map or costs file (read_file)
  // The method mmp-astar's defaults (method_defaults.hpp, design.md section 5.7): the
  // Planner, mmp plan and mmp bench read these, mmp_plan the same constants.
  m.attr("MMP_ASTAR_ALPHA") = mmp::kMmpAstarAlpha;
  m.attr("MMP_ASTAR_DECAY") = std::string(mmp::to_string(mmp::kMmpAstarDecay));
}

}  // namespace mmp_bindings
