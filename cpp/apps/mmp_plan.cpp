// mmp_plan: plan one query with the native core, no Python needed.
// Map + waypoints in, one JSON object out (docs/design.md section 9). Exit status 2
// for bad input (one line on stderr naming it), 1 for other failures.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "mmp/compat.hpp"
#include "mmp/errors.hpp"
#include "mmp/io.hpp"
#include "mmp/limits.hpp"
#include "mmp/method_defaults.hpp"
#include "mmp/result_json.hpp"
#include "mmp/search.hpp"

namespace {

std::string usage() {
  std::ostringstream alpha;  // the one default (method_defaults.hpp), as the JSON prints it
  alpha << mmp::kMmpAstarAlpha;
  return "usage: mmp_plan --map PATH [--map-index M] [--query-index N] [--start X,Y] [--goal X,Y]\n"
         "                [--waypoints \"X,Y;X,Y\"] [--alpha A] [--decay per-switch|normalised|progress]\n"
         "                [--weight W]\n"
         "                [--heuristic euclidean|octile|manhattan] [--diagonal always|no-corner-cut|never]\n"
         "                [--mode reference|fast] [--prefer-larger-g] [--skip-stale]\n"
         "                [--switch-on-free-only] [--admissible-finish]\n"
         "                [--compat off|llm-astar] [--indent N (0..16)]\n"
         "Plans one query and prints one JSON object. --query-index counts across all maps of an\n"
         "environment list unless --map-index picks one map. Maps: LLM-A* environment lists and\n"
         "MMP-A* query/scene files (.json), MovingAI .map and .scen. --compat llm-astar reproduces the\n"
         "published LLM-A* code (docs/design.md section 5): zero-length barriers absent, its waypoint filter, and\n"
         "with --waypoints but none kept f = g + 2h; without --waypoints it is A*.\n"
         "Defaults: --alpha " +
         alpha.str() + " and --decay " + mmp::to_string(mmp::kMmpAstarDecay) +
         " (the paper's MMP-A*; --alpha 1 is LLM-A*), --weight 1,\n"
         "--heuristic euclidean, --mode reference,\n"
         "--compat off, --indent none (one line); --diagonal: the map's convention, no-corner-cut for\n"
         "MovingAI .map/.scen (the rule of their optimal lengths), always for the other formats.\n";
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

int run(int argc, char** argv) {
  std::string map_path, start_text, goal_text, waypoints_text;
  bool waypoints_given = false;  // compat: --waypoints (even empty) makes it LLM-A* / MMP-A*
  mmp::Compat compat = mmp::Compat::Off;
  long long map_index = -1, query_index = -1;
  int indent = -1;
  bool diagonal_given = false;  // otherwise the map's convention (after loading)
  mmp::SearchOptions options;
  // With --waypoints this is MMP-A*: the paper's alpha and decay unless given (design.md section 5.7).
  options.alpha = mmp::kMmpAstarAlpha;
  options.decay = mmp::kMmpAstarDecay;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw mmp::InputError(arg + " needs a value");
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      std::cout << usage();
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
    else if (arg == "--heuristic")
      options.heuristic = mmp::parse_heuristic(value());
    else if (arg == "--diagonal") {
      options.diagonal = mmp::parse_diagonal(value());
      diagonal_given = true;
    } else if (arg == "--mode")
      mmp::apply_mode(value(), options);  // fast = --prefer-larger-g --skip-stale
    else if (arg == "--prefer-larger-g")
      options.prefer_larger_g = true;
    else if (arg == "--skip-stale")
      options.skip_stale = true;
    else if (arg == "--switch-on-free-only")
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
    } else
      throw mmp::InputError("unknown option '" + arg + "' (see --help)");
  }
  if (map_path.empty()) throw mmp::InputError("--map PATH is required (see --help)");

  std::vector<mmp::Scene> scenes = mmp::load_maps(map_path, compat);
  std::vector<std::size_t> query_counts;
  for (const mmp::Scene& s : scenes) query_counts.push_back(s.queries.size());
  const mmp::QueryLocation at = mmp::locate_query(query_counts, map_index, query_index, map_path);
  const std::size_t scene_i = at.scene, query_i = at.query;
  const mmp::Scene& scene = scenes[scene_i];
  // MovingAI's optimal lengths assume no corner cutting; other formats take the core's default.
  if (!diagonal_given && scene.format == "movingai") options.diagonal = mmp::Diagonal::NoCornerCut;
  const bool have_query = query_i < scene.queries.size();
  if ((start_text.empty() || goal_text.empty()) && !have_query) {
    throw mmp::InputError(map_path + " has no query: give --start X,Y and --goal X,Y");
  }
  const mmp::Cell start = start_text.empty() ? scene.queries[query_i].start : mmp::parse_point(start_text, "--start");
  const mmp::Cell goal = goal_text.empty() ? scene.queries[query_i].goal : mmp::parse_point(goal_text, "--goal");
  std::vector<mmp::Cell> waypoints = mmp::parse_points(waypoints_text, "--waypoints");
  std::vector<mmp::Cell> compat_dropped;
  if (compat == mmp::Compat::LlmAstar && waypoints_given) {
    mmp::CompatWaypoints f =
        mmp::llm_astar_waypoints(scene.grid, scene.horizontal, scene.vertical, start, goal, waypoints);
    waypoints = std::move(f.waypoints);
    compat_dropped = std::move(f.dropped);
    options.compat = compat;
  }

  mmp::SearchResult result = mmp::search(scene.grid, start, goal, waypoints, options);
  if (options.compat != mmp::Compat::Off) result.dropped_waypoints = compat_dropped;
  nlohmann::ordered_json out = nlohmann::ordered_json::parse(mmp::to_json(result));
  out["map"] = scene.name;
  out["width"] = scene.grid.width();
  out["height"] = scene.grid.height();
  out["start"] = {start.x(), start.y()};
  out["goal"] = {goal.x(), goal.y()};
  out["alpha"] = options.alpha;
  out["decay"] = mmp::to_string(options.decay);
  out["weight"] = options.weight;
  out["heuristic"] = mmp::to_string(options.heuristic);
  out["diagonal"] = mmp::to_string(options.diagonal);
  out["compat"] = mmp::to_string(compat);
  if (have_query && start_text.empty() && goal_text.empty() && !std::isnan(scene.queries[query_i].optimal_length)) {
    out["optimal_length"] = scene.queries[query_i].optimal_length;
  }
  // Names come from files and paths: replace invalid UTF-8 rather than fail.
  std::cout << out.dump(indent, ' ', false, nlohmann::ordered_json::error_handler_t::replace) << std::endl;
  return 0;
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
