// mmp_plan: plan one query with the native core, no Python needed.
// Map + waypoints in, one JSON object out (docs/design.md section 9). Exit status 2
// for bad input (one line on stderr naming it), 1 for other failures, 3 when the
// query has no path (the JSON still printed), as `mmp plan` (cli/outcome.py).
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "mmp/block_abstraction.hpp"
#include "mmp/coarse_route.hpp"
#include "mmp/compat.hpp"
#include "mmp/errors.hpp"
#include "mmp/io.hpp"
#include "mmp/limits.hpp"
#include "mmp/method_defaults.hpp"
#include "mmp/result_json.hpp"
#include "mmp/ros_map.hpp"
#include "mmp/search.hpp"
#include "mmp/text_rules.hpp"

#ifndef MMP_VERSION
#error "MMP_VERSION (the project version) is defined by CMakeLists.txt"
#endif

namespace {

// A query that ran and has no path (none exists, or a bound stopped the
// search): neither bad input (2) nor a failure (1), so a script can tell.
constexpr int kExitNotFound = 3;

std::string usage() {
  std::ostringstream alpha;  // the one default (method_defaults.hpp), as the JSON prints it
  alpha << mmp::kMmpAstarAlpha;
  return "usage: mmp_plan --map PATH [--map-index M] [--query-index N] [--start X,Y] [--goal X,Y]\n"
         "                [--waypoints \"X,Y;X,Y\"] [--alpha A] [--decay per-switch|normalised|progress]\n"
         "                [--weight W] [--corridor [--ring N] [--block B]]\n"
         "                [--heuristic auto|euclidean|octile|manhattan] [--diagonal always|no-corner-cut|never]\n"
         "                [--mode reference|fast] [--prefer-larger-g] [--skip-stale]\n"
         "                [--max-operations N] [--time-limit SECONDS]\n"
         "                [--switch-on-free-only] [--admissible-finish]\n"
         "                [--compat off|llm-astar] [--indent N (0..16)]\n"
         "                [--frame cell|world] [--unknown blocked|free] [--version]\n"
         "Plans one query and prints one JSON object. --query-index counts across all maps of an\n"
         "environment list unless --map-index picks one map. Maps: LLM-A* environment lists and\n"
         "MMP-A* query/scene files (.json), MovingAI .map and .scen, ROS map_server .yaml/.yml with a\n"
         "PGM image (P2/P5; PNG and other images: use `mmp plan`). ROS maps: unknown cells are blocked\n"
         "unless --unknown free; with --frame world, --start, --goal and --waypoints are metres X,Y in\n"
         "the map frame (y up), e.g. --start=-0.9,0.4 or --start -0.9,0.4; a map with a frame adds\n"
         "path_world (cell centres in metres). dropped_reasons says why each of dropped_waypoints was\n"
         "dropped (\"blocked\"; \"llm-astar filter\" under --compat llm-astar). A map with a frame\n"
         "also gives length_world (metres) and its resolution (metres per cell) after length.\n"
         "Exit status: 0 path found, 3 no path (the JSON still printed), 2 bad input, 1 other failure.\n"
         "--compat llm-astar reproduces the published LLM-A* code (docs/design.md section 5): zero-length\n"
         "barriers absent, its waypoint filter, and with --waypoints but none kept f = g + 2h; without\n"
         "--waypoints it is A*.\n"
         "--corridor: A* of heuristic weight --weight inside the offline coarse guide's block corridor\n"
         "(docs/design.md section 5.8: the coarse route over the (block, component) nodes of B x B blocks\n"
         "and N rings of their neighbours; the full map if the goal is not reached inside), as\n"
         "`mmp plan --method corridor:W/ringN/blockB`; not with --waypoints. The JSON adds corridor\n"
         "{weight, ring, block, route_nodes, allowed_nodes, fallback}, guide_operations and\n"
         "guide_build_operations (the map's abstraction build).\n"
         "Defaults: --alpha " +
         alpha.str() + " and --decay " + mmp::to_string(mmp::kMmpAstarDecay) +
         " (the paper's MMP-A*; --alpha 1 is LLM-A*), --weight 1, --ring " + std::to_string(mmp::kCorridorRing) +
         ", --block " + std::to_string(mmp::kCorridorBlock) +
         ",\n"
         "--heuristic auto, --mode " +
         std::string(mmp::kDefaultMode) +
         " (--mode reference: the paper's tie rule and counts),\n"
         "(auto: manhattan under --diagonal never, octile under always and no-corner-cut; euclidean, the\n"
         "published code's, under --mode reference and --compat llm-astar; the JSON's heuristic says which),\n"
         "no --max-operations / --time-limit (a search stopped by one prints found false and stopped\n"
         "\"operations\" or \"time\" with its counts so far),\n"
         "--compat off, --indent none (one line), --frame cell, --unknown blocked; --diagonal: the map's\n"
         "convention, no-corner-cut for MovingAI .map/.scen (the rule of their optimal lengths) and ROS\n"
         "maps (a robot does not pass between two blocked cells touching at a corner), always for the\n"
         "paper's JSON formats.\n";
}

double parse_number(const std::string& text, const std::string& flag) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0') throw mmp::InputError(flag + " '" + text + "' is not a number");
  return v;
}

long long parse_index(const std::string& text, const std::string& flag) {
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || v < 0)
    throw mmp::InputError(flag + " '" + text + "' is not a non-negative integer");
  if (errno == ERANGE) throw mmp::InputError(flag + " '" + text + "' is too large");
  return v;
}

// An integer flag in lo..hi.
std::int64_t parse_bounded(const std::string& text, const std::string& flag, std::int64_t lo, std::int64_t hi) {
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno == ERANGE || v < lo || v > hi) {
    throw mmp::InputError(flag + " '" + text + "' is not an integer in " + std::to_string(lo) + ".." +
                          std::to_string(hi));
  }
  return v;
}

// --start/--goal/--waypoints with --frame world: "X,Y" in metres, as `mmp plan`
// reads them (cli/main.py parse_world_point: two numbers as Python's float()
// reads them, finite), mapped to the cell holding them (map_frame.hpp); a
// point outside the map is a one-line error naming the flag.
mmp::Cell world_cell(const mmp::Scene& scene, const std::string& text, const std::string& flag) {
  const std::vector<double> values = mmp::text::parse_python_floats(text, ',').value_or(std::vector<double>());
  if (values.size() != 2 || !std::isfinite(values[0]) || !std::isfinite(values[1])) {
    throw mmp::InputError(flag + " " + mmp::text::quoted(text) + " is not X,Y in metres (two finite numbers)");
  }
  try {
    return scene.frame->to_cell(Eigen::Vector2d(values[0], values[1]), scene.name);
  } catch (const mmp::InputError& e) {
    throw mmp::InputError(flag + " " + text + ": " + e.what());
  }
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

// The object with `extra` entries put right after the named keys.
nlohmann::ordered_json with_beside(const nlohmann::ordered_json& in,
                                   const std::vector<std::pair<std::string, nlohmann::ordered_json>>& extra) {
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  for (auto it = in.begin(); it != in.end(); ++it) {
    out[it.key()] = it.value();
    for (const auto& [after, entry] : extra) {
      if (after == it.key()) out[entry.begin().key()] = entry.begin().value();
    }
  }
  return out;
}

int run(int argc, char** argv) {
  std::string map_path, start_text, goal_text, waypoints_text;
  bool waypoints_given = false;  // compat: --waypoints (even empty) makes it LLM-A* / MMP-A*
  mmp::Compat compat = mmp::Compat::Off;
  long long map_index = -1, query_index = -1;
  int indent = -1;
  bool diagonal_given = false;  // otherwise the map's convention (after loading)
  bool world = false;           // --frame world
  mmp::UnknownRule unknown = mmp::UnknownRule::Blocked;
  mmp::SearchOptions options;
  bool corridor = false;  // --corridor (design.md section 5.8)
  std::int64_t ring = mmp::kCorridorRing, block = mmp::kCorridorBlock;
  bool ring_given = false, block_given = false;
  // With --waypoints this is MMP-A*: SearchOptions' alpha and decay are the paper's
  // (method_defaults.hpp, design.md section 5.7). The mode is applied after the flags
  // are read, so --prefer-larger-g / --skip-stale win over it in any order.
  std::string mode = mmp::kDefaultMode;
  bool prefer_larger_g = false, skip_stale = false;
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    // --flag=value as well as --flag value (so --start=-0.9,0.4 reads as `mmp plan` reads it).
    std::optional<std::string> inline_value;
    const std::size_t eq = arg.find('=');
    if (arg.rfind("--", 0) == 0 && eq != std::string::npos) {
      inline_value = arg.substr(eq + 1);
      arg = arg.substr(0, eq);
    }
    const auto value = [&]() -> std::string {
      if (inline_value) {
        const std::string v = *inline_value;
        inline_value.reset();
        return v;
      }
      if (i + 1 >= argc) throw mmp::InputError(arg + " needs a value");
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      std::cout << usage();
      return 0;
    } else if (arg == "--version") {
      std::cout << "mmp_plan " << MMP_VERSION << "\n";
      return 0;
    } else if (arg == "--map")
      map_path = value();
    else if (arg == "--map-index")
      map_index = parse_index(value(), arg);
    else if (arg == "--query-index")
      query_index = parse_index(value(), arg);
    else if (arg == "--start")
      start_text = value();
    else if (arg == "--goal")
      goal_text = value();
    else if (arg == "--waypoints") {
      waypoints_text = value();
      waypoints_given = true;
    } else if (arg == "--compat")
      compat = mmp::parse_compat(value());
    else if (arg == "--alpha")
      options.alpha = parse_number(value(), arg);
    else if (arg == "--decay")
      options.decay = mmp::parse_decay(value());
    else if (arg == "--weight")
      options.weight = parse_number(value(), arg);
    else if (arg == "--corridor")
      corridor = true;
    else if (arg == "--ring") {
      ring = parse_bounded(value(), arg, 0, mmp::kMaxCorridorRing);
      ring_given = true;
    } else if (arg == "--block") {
      block = parse_bounded(value(), arg, 1, mmp::kMaxCorridorBlock);
      block_given = true;
    } else if (arg == "--heuristic")
      options.heuristic = mmp::parse_heuristic(value());
    else if (arg == "--diagonal") {
      options.diagonal = mmp::parse_diagonal(value());
      diagonal_given = true;
    } else if (arg == "--mode") {
      mode = value();
      mmp::SearchOptions check;
      try {
        mmp::apply_mode(mode, check);  // a bad name is reported here, naming the flag
      } catch (const mmp::InputError& e) {
        throw mmp::InputError(arg + ": " + e.what());
      }
    } else if (arg == "--prefer-larger-g")
      prefer_larger_g = true;
    else if (arg == "--skip-stale")
      skip_stale = true;
    else if (arg == "--max-operations")
      options.max_operations = parse_bounded(value(), arg, 1, std::numeric_limits<std::int64_t>::max());
    else if (arg == "--time-limit") {
      const std::string text = value();
      options.time_limit = parse_number(text, arg);
      if (!(options.time_limit > 0.0) || !std::isfinite(options.time_limit)) {
        throw mmp::InputError(arg + " '" + text + "' is not a number of seconds > 0");
      }
    } else if (arg == "--switch-on-free-only")
      options.switch_on_free_only = true;
    else if (arg == "--admissible-finish")
      options.admissible_finish = true;
    else if (arg == "--indent") {
      const std::string text = value();
      const long long n = parse_index(text, arg);
      // Checked before the cast: a value past INT_MAX would wrap.
      if (n > mmp::limits::kMaxIndent) {
        throw mmp::InputError(arg + " '" + text + "' is out of range 0.." + std::to_string(mmp::limits::kMaxIndent));
      }
      indent = static_cast<int>(n);
    } else if (arg == "--frame") {
      const std::string f = value();
      if (f != "cell" && f != "world") throw mmp::InputError("--frame '" + f + "' is not one of cell, world");
      world = f == "world";
    } else if (arg == "--unknown")
      unknown = mmp::parse_unknown_rule(value());
    else
      throw mmp::InputError("unknown option '" + arg + "' (see --help)");
    if (inline_value) throw mmp::InputError(arg + " takes no value");
  }
  if (map_path.empty()) throw mmp::InputError("--map PATH is required (see --help)");
  mmp::apply_mode(mode, options);  // fast = --prefer-larger-g --skip-stale
  options.prefer_larger_g = options.prefer_larger_g || prefer_larger_g;
  options.skip_stale = options.skip_stale || skip_stale;
  if (!corridor && (ring_given || block_given)) {
    throw mmp::InputError(std::string(ring_given ? "--ring" : "--block") + " is a setting of --corridor");
  }
  if (corridor && waypoints_given) {
    throw mmp::InputError("--corridor searches the coarse guide's corridor, not given waypoints: drop --waypoints");
  }

  std::vector<mmp::Scene> scenes = mmp::load_maps(map_path, compat, unknown);
  std::vector<std::size_t> query_counts;
  for (const mmp::Scene& s : scenes) query_counts.push_back(s.queries.size());
  const mmp::QueryLocation at = mmp::locate_query(query_counts, map_index, query_index, map_path);
  const std::size_t scene_i = at.scene, query_i = at.query;
  const mmp::Scene& scene = scenes[scene_i];
  // The map's own move rule (io.hpp format_diagonal): no-corner-cut for MovingAI and ROS maps.
  if (!diagonal_given) options.diagonal = mmp::format_diagonal(scene.format);
  // --heuristic auto by the mode's name, as the Python library resolves it (not by
  // the tie flags: --mode reference --skip-stale keeps the paper's Euclidean h).
  options.heuristic =
      mmp::resolve_heuristic(options.heuristic, options.diagonal, mode == "reference" || compat != mmp::Compat::Off);
  check_not_fully_blocked(scene, map_path, unknown);
  const bool have_query = query_i < scene.queries.size();
  if ((start_text.empty() || goal_text.empty()) && !have_query) {
    throw mmp::InputError(map_path + " has no query: give --start X,Y and --goal X,Y");
  }
  if (world && !scene.frame) {
    throw mmp::InputError("--frame world: " + map_path +
                          " has no world frame (only a ROS map YAML with resolution and origin has one)");
  }
  const auto point = [&](const std::string& text, const char* flag) {
    return world ? world_cell(scene, text, flag) : mmp::parse_point(text, flag);
  };
  const mmp::Cell start = start_text.empty() ? scene.queries[query_i].start : point(start_text, "--start");
  const mmp::Cell goal = goal_text.empty() ? scene.queries[query_i].goal : point(goal_text, "--goal");
  std::vector<mmp::Cell> waypoints;
  if (!world) {
    waypoints = mmp::parse_points(waypoints_text, "--waypoints");
  } else if (!waypoints_text.empty()) {  // as `mmp plan`: every ';'-separated part is a point
    std::size_t begin = 0;
    while (true) {
      const std::size_t semi = waypoints_text.find(';', begin);
      waypoints.push_back(world_cell(
          scene, waypoints_text.substr(begin, semi == std::string::npos ? semi : semi - begin), "--waypoints"));
      if (semi == std::string::npos) break;
      begin = semi + 1;
    }
  }
  // "blocked" alone would hide the fix: say the cell was unknown in the image.
  for (const auto& [cell, what] : {std::pair{start, "start"}, std::pair{goal, "goal"}}) {
    if (unknown == mmp::UnknownRule::Blocked && scene.cell_unknown(cell)) {
      throw mmp::InputError(std::string(what) + " (" + std::to_string(cell.x()) + ", " + std::to_string(cell.y()) +
                            ") is on an unknown cell of " + scene.name +
                            " (unknown cells are blocked unless --unknown free)");
    }
  }
  std::vector<mmp::Cell> compat_dropped;
  if (compat == mmp::Compat::LlmAstar && waypoints_given) {
    mmp::CompatWaypoints f =
        mmp::llm_astar_waypoints(scene.grid, scene.horizontal, scene.vertical, start, goal, waypoints);
    waypoints = std::move(f.waypoints);
    compat_dropped = std::move(f.dropped);
    options.compat = compat;
  }

  // The block corridor (design.md section 5.8), as `mmp plan --method corridor:W/ringN/blockB`
  // builds it: the coarse guide's abstraction of the map (rep_clearance 0, the search's
  // diagonal rule) and the core's corridor of the query (coarse_route.hpp).
  std::optional<mmp::BlockCorridor> corridor_nodes;
  std::int64_t build_operations = 0;
  if (corridor) {
    mmp::BlockAbstractionParams params;
    params.block = block;
    params.diagonal = options.diagonal;
    params.rep_clearance = 0;
    // The coarse guide's memory guard (block_abstraction.hpp), before the build.
    mmp::check_abstraction_memory(scene.grid.width(), scene.grid.height(), block, mmp::available_memory());
    const auto abstraction = mmp::block_abstraction_of(scene.grid, params);
    corridor_nodes = mmp::block_corridor(*abstraction, start, goal, ring);
    build_operations = abstraction->build_operations();
    const std::vector<std::int64_t> allowed(corridor_nodes->allowed.begin(), corridor_nodes->allowed.end());
    options.corridor = std::make_shared<const mmp::Corridor>(mmp::make_corridor(abstraction->labels(), allowed));
  }

  // No coarse route: start and goal are in different components, answered without a search.
  mmp::SearchResult result = corridor_nodes && corridor_nodes->route_nodes == 0
                                 ? mmp::unreachable_result(scene.grid, start, goal, options)
                                 : mmp::search(scene.grid, start, goal, waypoints, options);
  if (options.compat != mmp::Compat::Off) result.dropped_waypoints = compat_dropped;
  // Why each waypoint was dropped, in the words `mmp plan` uses for the same
  // drop (guidance/planner.py PlanResult.to_dict): the search drops a waypoint
  // on a blocked cell; compat's filter decides alone under --compat llm-astar.
  const char* reason = options.compat != mmp::Compat::Off ? mmp::kCompatFilterReason : "blocked";
  nlohmann::ordered_json reasons = nlohmann::ordered_json::array();
  for (std::size_t k = 0; k < result.dropped_waypoints.size(); ++k) reasons.push_back(reason);
  std::vector<std::pair<std::string, nlohmann::ordered_json>> beside;
  beside.emplace_back("dropped_waypoints", nlohmann::ordered_json{{"dropped_reasons", reasons}});
  if (scene.frame) {  // the cell path in metres, cell centres (as `mmp plan --json`)
    nlohmann::ordered_json metres = nlohmann::ordered_json::array();
    for (const mmp::Cell& c : result.path) {
      const Eigen::Vector2d w = scene.frame->to_world(c, scene.name);
      metres.push_back({w.x(), w.y()});
    }
    beside.emplace_back("path", nlohmann::ordered_json{{"path_world", metres}});
    beside.emplace_back("length", nlohmann::ordered_json{{"length_world", result.length * scene.frame->resolution}});
    beside.emplace_back("length", nlohmann::ordered_json{{"resolution", scene.frame->resolution}});
  }
  nlohmann::ordered_json out = with_beside(nlohmann::ordered_json::parse(mmp::to_json(result)), beside);
  out["map"] = scene.name;
  out["width"] = scene.grid.width();
  out["height"] = scene.grid.height();
  out["start"] = {start.x(), start.y()};
  out["goal"] = {goal.x(), goal.y()};
  out["alpha"] = options.alpha;
  out["decay"] = mmp::to_string(options.decay);
  out["weight"] = options.weight;
  out["heuristic"] = mmp::to_string(result.heuristic);
  out["diagonal"] = mmp::to_string(options.diagonal);
  out["compat"] = mmp::to_string(compat);
  out["mode"] = mode;
  out["max_operations"] = options.max_operations > 0 ? nlohmann::ordered_json(options.max_operations) : nullptr;
  out["time_limit"] = options.time_limit > 0.0 ? nlohmann::ordered_json(options.time_limit) : nullptr;
  if (scene.format == "ros") out["unknown"] = mmp::to_string(unknown);
  if (corridor_nodes) {
    out["corridor"] = {{"weight", options.weight},
                       {"ring", ring},
                       {"block", block},
                       {"route_nodes", corridor_nodes->route_nodes},
                       {"allowed_nodes", corridor_nodes->allowed.size()},
                       {"fallback", result.corridor_fallback}};
    out["guide_operations"] = corridor_nodes->guide_operations;
    out["guide_build_operations"] = build_operations;
  }
  if (have_query && start_text.empty() && goal_text.empty() && !std::isnan(scene.queries[query_i].optimal_length)) {
    out["optimal_length"] = scene.queries[query_i].optimal_length;
  }
  // Names come from files and paths: replace invalid UTF-8 rather than fail.
  std::cout << out.dump(indent, ' ', false, nlohmann::ordered_json::error_handler_t::replace) << std::endl;
  return result.found ? 0 : kExitNotFound;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const mmp::InputError& e) {
    std::cerr << "mmp_plan: error: " << e.what() << std::endl;
    return 2;
  } catch (const std::bad_alloc&) {
    std::cerr << "mmp_plan: error: out of memory" << std::endl;
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "mmp_plan: error: " << e.what() << std::endl;
    return 1;
  }
}
