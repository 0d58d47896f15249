// mmp_plan's flags: usage, --version and the reading of argv into PlanArgs.
#include "plan_args.hpp"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <utility>

#include "mmp/coarse_route.hpp"
#include "mmp/errors.hpp"
#include "mmp/limits.hpp"

#ifndef MMP_VERSION
#error "MMP_VERSION (the project version) is defined by CMakeLists.txt"
#endif

namespace mmp_plan {

bool RobotFlags::npy() const {
  if (costs_path.size() < 4) return false;
  std::string tail = costs_path.substr(costs_path.size() - 4);
  for (char& ch : tail) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return tail == ".npy";
}

namespace {

// The flags, the maps read, the output and the exit statuses.
std::string usage_synopsis() {
  return "usage: mmp_plan --map PATH [--map-index M] [--query-index N] [--start X,Y] [--goal X,Y]\n"
         "                [--waypoints \"X,Y;X,Y\"] [--alpha A] [--decay per-switch|normalised|progress]\n"
         "                [--weight W] [--corridor [--ring N] [--block B]]\n"
         "                [--heuristic auto|euclidean|octile|manhattan] [--diagonal always|no-corner-cut|never]\n"
         "                [--mode reference|fast] [--prefer-larger-g] [--skip-stale]\n"
         "                [--max-operations N] [--time-limit SECONDS]\n"
         "                [--switch-on-free-only] [--admissible-finish]\n"
         "                [--compat off|llm-astar] [--indent N (0..16)]\n"
         "                [--frame cell|world] [--unknown blocked|free]\n"
         "                [--robot-radius R [--inflation-radius D] [--cost-scaling-factor K]]\n"
         "                [--costs FILE.pgm|FILE.npy] [--cost-travel-multiplier M] [--version]\n"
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
         "--waypoints it is A*.\n";
}

// --corridor and the robot flags.
std::string usage_options() {
  return "--corridor: A* of heuristic weight --weight inside the offline coarse guide's block corridor\n"
         "(docs/design.md section 5.8: the coarse route over the (block, component) nodes of B x B blocks\n"
         "and N rings of their neighbours; the full map if the goal is not reached inside), as\n"
         "`mmp plan --method corridor:W/ringN/blockB`; not with --waypoints. The JSON adds corridor\n"
         "{weight, ring, block, route_nodes, allowed_nodes, fallback}, guide_operations and\n"
         "guide_build_operations (the map's abstraction build).\n"
         "--robot-radius R: the map inflated as Nav2 does (docs/design.md section 14): a cell within R of an\n"
         "obstacle is blocked, one at distance d up to --inflation-radius costs 1 + M exp(-K (d - R)) a step\n"
         "(Nav2's defaults: --inflation-radius 0.55, --cost-scaling-factor 10, --cost-travel-multiplier 2);\n"
         "metres on a map with a world frame (ROS YAML), cells otherwise. --costs FILE: a saved costmap, an\n"
         "8-bit PGM of Nav2's values, one per map cell (254 lethal and 253 inscribed block, 255 unknown as\n"
         "--unknown, 0 free costs 1, 1..252 cost 1 + M c / 252 as Smac 2D), or a .npy of float travel costs\n"
         "(np.save: float32/float64 [y, x], each >= 1, inf blocks); PNG: use `mmp plan`.\n"
         "With either, a move costs its length times the cost of the cell it enters; the JSON's cost is the\n"
         "path's, clearance its least distance to an obstacle (metres under a frame), and reason says why\n"
         "a robot found no path where the occupancy map has one.\n";
}

// The defaults, from method_defaults.hpp as the JSON prints them.
std::string usage_defaults() {
  std::ostringstream alpha;  // the one default (method_defaults.hpp), as the JSON prints it
  alpha << mmp::kMmpAstarAlpha;
  return "Defaults: --alpha " + alpha.str() + " and --decay " + mmp::to_string(mmp::kMmpAstarDecay) +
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

std::string usage() { return usage_synopsis() + usage_options() + usage_defaults(); }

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

// argv one flag at a time, --flag=value as well as --flag value (so
// --start=-0.9,0.4 reads as `mmp plan` reads it).
class ArgReader {
 public:
  ArgReader(int argc, char** argv) : argc_(argc), argv_(argv) {}

  // Moves to the next flag; false past the last.
  bool next() {
    if (++i_ >= argc_) return false;
    arg_ = argv_[i_];
    inline_value_.reset();
    const std::size_t eq = arg_.find('=');
    if (arg_.rfind("--", 0) == 0 && eq != std::string::npos) {
      inline_value_ = arg_.substr(eq + 1);
      arg_ = arg_.substr(0, eq);
    }
    return true;
  }
  const std::string& flag() const { return arg_; }
  // The flag's value: the text after '=', else the next argument.
  std::string value() {
    if (inline_value_) {
      const std::string v = *inline_value_;
      inline_value_.reset();
      return v;
    }
    if (i_ + 1 >= argc_) throw mmp::InputError(arg_ + " needs a value");
    return argv_[++i_];
  }
  // After a flag is read: a '=value' it did not take is an error.
  void check_value_taken() const {
    if (inline_value_) throw mmp::InputError(arg_ + " takes no value");
  }

 private:
  int argc_;
  char** argv_;
  int i_ = 0;
  std::string arg_;
  std::optional<std::string> inline_value_;
};

// The map, the query and its points.
bool read_query_flag(ArgReader& r, PlanArgs& a) {
  const std::string& arg = r.flag();
  if (arg == "--map")
    a.map_path = r.value();
  else if (arg == "--map-index")
    a.map_index = parse_index(r.value(), arg);
  else if (arg == "--query-index")
    a.query_index = parse_index(r.value(), arg);
  else if (arg == "--start")
    a.start_text = r.value();
  else if (arg == "--goal")
    a.goal_text = r.value();
  else if (arg == "--waypoints") {
    a.waypoints_text = r.value();
    a.waypoints_given = true;
  } else if (arg == "--compat")
    a.compat = mmp::parse_compat(r.value());
  else if (arg == "--frame") {
    const std::string f = r.value();
    if (f != "cell" && f != "world") throw mmp::InputError("--frame '" + f + "' is not one of cell, world");
    a.world = f == "world";
  } else if (arg == "--unknown")
    a.unknown = mmp::parse_unknown_rule(r.value());
  else
    return false;
  return true;
}

// --mode: a bad name is reported here, naming the flag; applied after all flags.
void read_mode(ArgReader& r, PlanArgs& a) {
  a.mode = r.value();
  mmp::SearchOptions check;
  try {
    mmp::apply_mode(a.mode, check);
  } catch (const mmp::InputError& e) {
    throw mmp::InputError(r.flag() + ": " + e.what());
  }
}

// The search's settings and bounds.
bool read_search_flag(ArgReader& r, PlanArgs& a) {
  const std::string& arg = r.flag();
  mmp::SearchOptions& o = a.options;
  if (arg == "--alpha")
    o.alpha = parse_number(r.value(), arg);
  else if (arg == "--decay")
    o.decay = mmp::parse_decay(r.value());
  else if (arg == "--weight")
    o.weight = parse_number(r.value(), arg);
  else if (arg == "--heuristic")
    o.heuristic = mmp::parse_heuristic(r.value());
  else if (arg == "--diagonal") {
    o.diagonal = mmp::parse_diagonal(r.value());
    a.diagonal_given = true;
  } else if (arg == "--mode")
    read_mode(r, a);
  else if (arg == "--prefer-larger-g")
    a.prefer_larger_g = true;
  else if (arg == "--skip-stale")
    a.skip_stale = true;
  else if (arg == "--max-operations")
    o.max_operations = parse_bounded(r.value(), arg, 1, std::numeric_limits<std::int64_t>::max());
  else if (arg == "--time-limit") {
    const std::string text = r.value();
    o.time_limit = parse_number(text, arg);
    if (!(o.time_limit > 0.0) || !std::isfinite(o.time_limit)) {
      throw mmp::InputError(arg + " '" + text + "' is not a number of seconds > 0");
    }
  } else if (arg == "--switch-on-free-only")
    o.switch_on_free_only = true;
  else if (arg == "--admissible-finish")
    o.admissible_finish = true;
  else
    return false;
  return true;
}

// --corridor and its settings, --indent.
bool read_corridor_or_output_flag(ArgReader& r, PlanArgs& a) {
  const std::string& arg = r.flag();
  if (arg == "--corridor")
    a.corridor = true;
  else if (arg == "--ring") {
    a.ring = parse_bounded(r.value(), arg, 0, mmp::kMaxCorridorRing);
    a.ring_given = true;
  } else if (arg == "--block") {
    a.block = parse_bounded(r.value(), arg, 1, mmp::kMaxCorridorBlock);
    a.block_given = true;
  } else if (arg == "--indent") {
    const std::string text = r.value();
    const long long n = parse_index(text, arg);
    // Checked before the cast: a value past INT_MAX would wrap.
    if (n > mmp::limits::kMaxIndent) {
      throw mmp::InputError(arg + " '" + text + "' is out of range 0.." + std::to_string(mmp::limits::kMaxIndent));
    }
    a.indent = static_cast<int>(n);
  } else
    return false;
  return true;
}

// --robot-radius, Nav2's inflation flags and --costs.
bool read_robot_flag(ArgReader& r, RobotFlags& robot) {
  const std::string& arg = r.flag();
  if (arg == "--robot-radius")
    robot.robot_radius = parse_number(r.value(), arg);
  else if (arg == "--inflation-radius")
    robot.inflation_radius = parse_number(r.value(), arg);
  else if (arg == "--cost-scaling-factor")
    robot.cost_scaling_factor = parse_number(r.value(), arg);
  else if (arg == "--cost-travel-multiplier")
    robot.cost_travel_multiplier = parse_number(r.value(), arg);
  else if (arg == "--costs") {
    robot.costs_path = r.value();
    if (robot.costs_path.empty()) throw mmp::InputError("--costs needs a file name");
  } else
    return false;
  return true;
}

void check_robot_flags(const RobotFlags& r, mmp::Compat compat) {
  if (!r.costs_path.empty() && r.robot_radius) {
    throw mmp::InputError("--costs and --robot-radius are exclusive (a saved costmap is inflated already)");
  }
  std::string needs;  // inflation flags without the radius they inflate around
  for (const auto& [flag, given] :
       {std::pair{"--inflation-radius", r.inflation_radius.has_value()},
        std::pair{"--cost-scaling-factor", r.cost_scaling_factor.has_value()},
        std::pair{"--cost-travel-multiplier", r.cost_travel_multiplier.has_value() && r.costs_path.empty()}}) {
    if (given) needs += (needs.empty() ? "" : ", ") + std::string(flag);
  }
  if (!needs.empty() && !r.robot_radius) {
    throw mmp::InputError(needs + " need --robot-radius (the inflation is around the robot's radius)");
  }
  if (r.costed() && compat != mmp::Compat::Off) {
    throw mmp::InputError(std::string("--compat llm-astar takes no costs (its moves cost their length): drop ") +
                          (r.robot_radius ? "--robot-radius" : "--costs"));
  }
  if (r.npy() && r.cost_travel_multiplier) {
    throw mmp::InputError(
        "--cost-travel-multiplier scales a costmap image's values; a .npy holds travel costs already");
  }
}

// The checks of the flags together, once all are read; applies --mode.
void finish_args(PlanArgs& a) {
  if (a.map_path.empty()) throw mmp::InputError("--map PATH is required (see --help)");
  mmp::apply_mode(a.mode, a.options);  // fast = --prefer-larger-g --skip-stale
  a.options.prefer_larger_g = a.options.prefer_larger_g || a.prefer_larger_g;
  a.options.skip_stale = a.options.skip_stale || a.skip_stale;
  if (!a.corridor && (a.ring_given || a.block_given)) {
    throw mmp::InputError(std::string(a.ring_given ? "--ring" : "--block") + " is a setting of --corridor");
  }
  if (a.corridor && a.waypoints_given) {
    throw mmp::InputError("--corridor searches the coarse guide's corridor, not given waypoints: drop --waypoints");
  }
  check_robot_flags(a.robot, a.compat);
}

}  // namespace

ParsedArgs parse_args(int argc, char** argv) {
  ParsedArgs parsed;
  PlanArgs& a = parsed.args;
  ArgReader r(argc, argv);
  while (r.next()) {
    const std::string& arg = r.flag();
    if (arg == "--help" || arg == "-h") {
      parsed.print_and_exit = usage();
      return parsed;
    }
    if (arg == "--version") {
      parsed.print_and_exit = std::string("mmp_plan ") + MMP_VERSION + "\n";
      return parsed;
    }
    if (!read_query_flag(r, a) && !read_search_flag(r, a) && !read_corridor_or_output_flag(r, a) &&
        !read_robot_flag(r, a.robot)) {
      throw mmp::InputError("unknown option '" + arg + "' (see --help)");
    }
    r.check_value_taken();
  }
  finish_args(a);
  return parsed;
}

}  // namespace mmp_plan
