// mmp_plan's robot costs (--robot-radius, --costs): the travel costs the
// search reads, the messages when they block a start, a goal or every path,
// and the path's clearance (docs/design.md section 14).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "mmp/io.hpp"
#include "mmp/search.hpp"
#include "plan_args.hpp"

namespace mmp_plan {

// The unit of the radii per cell: the map's resolution under a world frame, else 1.
double cell_size(const mmp::Scene& scene);

// Sets options.costs as the flags ask (r.costed() must hold); a start or goal
// free on the map but blocked by them is an InputError saying which and why.
void add_robot_costs(const RobotFlags& r, const mmp::Scene& scene, mmp::UnknownRule unknown, const mmp::Cell& start,
                     const mmp::Cell& goal, mmp::SearchOptions& options);

// The least distance from a path cell's centre to the nearest blocked cell's
// centre (resolution's unit); none for no path or a map without obstacles.
std::optional<double> path_clearance(const mmp::Grid& grid, const std::vector<mmp::Cell>& path, double resolution);

// Why a costed search found no path, when the occupancy map alone has one ("" otherwise).
std::string no_path_reason(const RobotFlags& r, const mmp::Grid& grid, const mmp::Cell& start, const mmp::Cell& goal,
                           mmp::Diagonal diagonal, bool world);

}  // namespace mmp_plan
