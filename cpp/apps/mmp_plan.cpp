// mmp_plan: plan one query with the native core, no Python needed.
// Map + waypoints in, one JSON object out (docs/design.md section 9). Exit status 2
// for bad input (one line on stderr naming it), 1 for other failures, 3 when the
// query has no path (the JSON still printed), as `mmp plan` (cli/outcome.py).
// The parts, in cpp/apps/mmp_plan/: plan_args (the flags), plan_run (the map,
// the query, the costs and the search), plan_costs (--robot-radius, --costs)
// and plan_json (the JSON object).
#include <exception>
#include <iostream>
#include <new>
#include <nlohmann/json.hpp>

#include "mmp/errors.hpp"
#include "mmp_plan/plan_args.hpp"
#include "mmp_plan/plan_json.hpp"
#include "mmp_plan/plan_run.hpp"

namespace {

// A query that ran and has no path (none exists, or a bound stopped the
// search): neither bad input (2) nor a failure (1), so a script can tell.
constexpr int kExitNotFound = 3;

int run(int argc, char** argv) {
  const mmp_plan::ParsedArgs parsed = mmp_plan::parse_args(argc, argv);
  if (parsed.print_and_exit) {  // --help, --version
    std::cout << *parsed.print_and_exit;
    return 0;
  }
  const mmp_plan::PlanOutcome outcome = mmp_plan::plan(parsed.args);
  const nlohmann::ordered_json out = mmp_plan::plan_json(parsed.args, outcome);
  // Names come from files and paths: replace invalid UTF-8 rather than fail.
  std::cout << out.dump(parsed.args.indent, ' ', false, nlohmann::ordered_json::error_handler_t::replace) << std::endl;
  if (!outcome.no_path.empty()) std::cerr << "mmp_plan: " << outcome.no_path << std::endl;
  return outcome.result.found ? 0 : kExitNotFound;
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
