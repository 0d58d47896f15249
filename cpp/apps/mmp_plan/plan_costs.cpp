// mmp_plan's robot costs: Nav2's inflation, a saved costmap (PGM or .npy)
// and the messages `mmp plan` gives for them (python/mmp_astar/cli/robot.py).
#include "plan_costs.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>

#include "mmp/costmap_file.hpp"
#include "mmp/errors.hpp"
#include "mmp/inflation.hpp"
#include "mmp/npy_costs.hpp"

namespace mmp_plan {
namespace {

// The travel costs the flags ask for, made for the scene's grid; `values`
// gets a costmap file's values (for the messages).
std::shared_ptr<const mmp::CellCosts> robot_costs(const RobotFlags& r, const mmp::Scene& scene, double resolution,
                                                  mmp::UnknownRule unknown, mmp::CostmapValues& values) {
  const mmp::InflationOptions defaults;
  const double multiplier = r.cost_travel_multiplier.value_or(defaults.cost_travel_multiplier);
  std::vector<float> costs;
  if (r.robot_radius) {
    mmp::InflationOptions o;
    o.robot_radius = *r.robot_radius;
    o.inflation_radius = r.inflation_radius.value_or(defaults.inflation_radius);
    o.cost_scaling_factor = r.cost_scaling_factor.value_or(defaults.cost_scaling_factor);
    o.cost_travel_multiplier = multiplier;
    o.resolution = resolution;
    costs = mmp::inflate(scene.grid, o);
  } else if (r.npy()) {
    costs = mmp::read_npy_costs(r.costs_path, scene.grid.width(), scene.grid.height());
  } else {
    values = mmp::read_costmap_pgm(r.costs_path);
    mmp::check_costmap_size(values, scene.grid.width(), scene.grid.height(), r.costs_path);
    costs = mmp::costmap_travel_costs(values, multiplier, unknown);
  }
  return mmp::CellCosts::for_grid(scene.grid, costs.data(), scene.grid.width());
}

std::string distance_text(double d, bool world) {
  std::ostringstream s;
  s << d << (world ? " m" : " cells");
  return s.str();
}

// A start or goal free on the map but blocked by the robot's size or the costmap: say which and by how much.
void check_endpoint_cost(const RobotFlags& r, const mmp::Scene& scene, const mmp::CellCosts& costs,
                         const mmp::CostmapValues& values, const mmp::Cell& c, const char* what, double resolution) {
  if (scene.grid.blocked(c) || !costs.blocks(c.x(), c.y())) return;  // the search's own check says the rest
  const std::string at = std::string(what) + " (" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ")";
  if (r.robot_radius) {
    const std::vector<float> d = mmp::distance_transform(scene.grid, resolution);
    const double clearance = d[static_cast<std::size_t>(c.y()) * scene.grid.width() + c.x()];
    const bool world = scene.frame.has_value();
    throw mmp::InputError(at + " is inside the robot's inflated zone: its clearance " +
                          distance_text(clearance, world) + " is within the robot radius " +
                          distance_text(*r.robot_radius, world));
  }
  if (values.values.empty()) throw mmp::InputError(at + " costs inf in " + r.costs_path + " (blocked)");  // a .npy
  const int v = values.values[static_cast<std::size_t>(c.y()) * values.width + c.x()];
  throw mmp::InputError(at + " is on a cell the costmap " + r.costs_path + " blocks (value " + std::to_string(v) +
                        ", " + mmp::costmap_value_meaning(v) + ")");
}

}  // namespace

double cell_size(const mmp::Scene& scene) { return scene.frame ? scene.frame->resolution : 1.0; }

void add_robot_costs(const RobotFlags& r, const mmp::Scene& scene, mmp::UnknownRule unknown, const mmp::Cell& start,
                     const mmp::Cell& goal, mmp::SearchOptions& options) {
  const double resolution = cell_size(scene);
  mmp::CostmapValues values;
  options.costs = robot_costs(r, scene, resolution, unknown, values);
  check_endpoint_cost(r, scene, *options.costs, values, start, "start", resolution);
  check_endpoint_cost(r, scene, *options.costs, values, goal, "goal", resolution);
}

std::optional<double> path_clearance(const mmp::Grid& grid, const std::vector<mmp::Cell>& path, double resolution) {
  if (path.empty()) return std::nullopt;
  const std::vector<float> d = mmp::distance_transform(grid, resolution);
  float least = std::numeric_limits<float>::infinity();
  for (const mmp::Cell& c : path) least = std::min(least, d[static_cast<std::size_t>(c.y()) * grid.width() + c.x()]);
  return std::isfinite(least) ? std::optional<double>(static_cast<double>(least)) : std::nullopt;
}

std::string no_path_reason(const RobotFlags& r, const mmp::Grid& grid, const mmp::Cell& start, const mmp::Cell& goal,
                           mmp::Diagonal diagonal, bool world) {
  mmp::SearchOptions plain;
  plain.diagonal = diagonal;
  plain.heuristic = mmp::resolve_heuristic(mmp::Heuristic::Auto, diagonal, false);
  mmp::Grid bare = grid;
  bare.set_costs(nullptr);
  if (!mmp::search(bare, start, goal, {}, plain).found) return "";
  if (r.robot_radius) {
    const std::string radius = distance_text(*r.robot_radius, world);
    return "no path for a robot of radius " + radius + ": every way from start to goal passes within " + radius +
           " of an obstacle (the occupancy map alone has a path)";
  }
  return "no path on the costmap " + r.costs_path +
         ": its blocking cells cut every way from start to goal (the occupancy map alone has a path)";
}

}  // namespace mmp_plan
