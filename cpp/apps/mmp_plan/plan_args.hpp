// mmp_plan's flags (usage() lists them), read into one PlanArgs and checked
// together before any file is read, in the words `mmp plan` uses.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "mmp/compat.hpp"
#include "mmp/io.hpp"
#include "mmp/method_defaults.hpp"
#include "mmp/search.hpp"

namespace mmp_plan {

// --robot-radius, Nav2's inflation flags and --costs, as `mmp plan` reads them
// (python/mmp_astar/cli/robot.py; the same checks and words).
struct RobotFlags {
  std::optional<double> robot_radius, inflation_radius, cost_scaling_factor, cost_travel_multiplier;
  std::string costs_path;
  bool costed() const { return robot_radius.has_value() || !costs_path.empty(); }
  bool npy() const;  // --costs names a .npy of travel costs (by its extension, any case)
};

struct PlanArgs {
  std::string map_path, start_text, goal_text, waypoints_text;
  bool waypoints_given = false;  // compat: --waypoints (even empty) makes it LLM-A* / MMP-A*
  mmp::Compat compat = mmp::Compat::Off;
  long long map_index = -1, query_index = -1;
  int indent = -1;
  bool diagonal_given = false;  // otherwise the map's convention (after loading)
  bool world = false;           // --frame world
  mmp::UnknownRule unknown = mmp::UnknownRule::Blocked;
  // With --waypoints this is MMP-A*: SearchOptions' alpha and decay are the paper's
  // (method_defaults.hpp, design.md section 5.7). The mode is applied after the flags
  // are read, so --prefer-larger-g / --skip-stale win over it in any order.
  mmp::SearchOptions options;
  bool corridor = false;  // --corridor (design.md section 5.8)
  std::int64_t ring = mmp::kCorridorRing, block = mmp::kCorridorBlock;
  bool ring_given = false, block_given = false;
  std::string mode = mmp::kDefaultMode;
  bool prefer_larger_g = false, skip_stale = false;
  RobotFlags robot;  // --robot-radius, Nav2's inflation flags, --costs (docs/design.md section 14)
};

// The flags read, or, for --help and --version, the text to print (exit 0):
// the first of those two ends the reading, as it ends the program.
struct ParsedArgs {
  PlanArgs args;
  std::optional<std::string> print_and_exit;
};

// Throws mmp::InputError naming the flag for a bad flag or value, a missing
// --map and flags that exclude each other; applies --mode to args.options.
ParsedArgs parse_args(int argc, char** argv);

}  // namespace mmp_plan
