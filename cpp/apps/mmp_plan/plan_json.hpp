// mmp_plan's output: one JSON object, the core's result (result_json.hpp)
// with the query, its settings and, by map and flags, the world frame, the
// corridor and the robot's clearance added (docs/design.md section 9).
#pragma once

#include <nlohmann/json.hpp>

#include "plan_args.hpp"
#include "plan_run.hpp"

namespace mmp_plan {

nlohmann::ordered_json plan_json(const PlanArgs& a, const PlanOutcome& o);

}  // namespace mmp_plan
