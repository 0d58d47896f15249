#include "mmp/compat.hpp"

#include <algorithm>

#include "mmp/errors.hpp"

namespace mmp {

Compat parse_compat(const std::string& name) {
  if (name == "off") return Compat::Off;
  if (name == "llm-astar") return Compat::LlmAstar;
  throw InputError("compat mode '" + name + "' is not one of off, llm-astar");
}

const char* to_string(Compat c) { return c == Compat::LlmAstar ? "llm-astar" : "off"; }

namespace {

// Does barrier b cover position `along` of its line? `exclusive_end`: as the
// published obstacle set reads it, range(from, to) (empty when from >= to);
// otherwise as the cell model rasterises it (both ends, either order).
bool covers(const Barrier& b, std::int32_t line, std::int32_t along, bool exclusive_end) {
  if (b.line != line) return false;
  if (exclusive_end) return b.from <= along && along < b.to;
  return std::min(b.from, b.to) <= along && along <= std::max(b.from, b.to);
}

bool in_published_obstacle_set(const Grid& grid, const std::vector<Barrier>& horizontal,
                               const std::vector<Barrier>& vertical, const Cell& c) {
  bool on_barrier = false;
  for (const Barrier& b : horizontal) {
    if (covers(b, c.y(), c.x(), true)) return true;
    on_barrier = on_barrier || covers(b, c.y(), c.x(), false);
  }
  for (const Barrier& b : vertical) {
    if (covers(b, c.x(), c.y(), true)) return true;
    on_barrier = on_barrier || covers(b, c.x(), c.y(), false);
  }
  return !on_barrier && grid.blocked(c);
}

}  // namespace

CompatWaypoints llm_astar_waypoints(const Grid& grid, const std::vector<Barrier>& horizontal,
                                    const std::vector<Barrier>& vertical, const Cell& start, const Cell& goal,
                                    const std::vector<Cell>& given) {
  CompatWaypoints out;
  std::vector<Cell> kept;
  for (const Cell& w : given) {
    // The strict interior also keeps the border out of the obstacle-set test.
    const bool interior = 1 < w.x() && w.x() < grid.width() - 2 && 1 < w.y() && w.y() < grid.height() - 2;
    if (interior && !in_published_obstacle_set(grid, horizontal, vertical, w)) {
      kept.push_back(w);
    } else {
      out.dropped.push_back(w);
    }
  }
  auto begin = kept.begin();
  auto end = kept.end();
  if (begin != end && *begin == start) ++begin;
  if (begin != end && *(end - 1) == goal) --end;
  out.waypoints.assign(begin, end);
  return out;
}

}  // namespace mmp
