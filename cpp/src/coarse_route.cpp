#include "mmp/coarse_route.hpp"

#include <algorithm>
#include <cmath>
#include <queue>
#include <string>
#include <tuple>

#include "mmp/errors.hpp"

namespace mmp {

namespace {

void check_node(const BlockAbstraction& a, std::int64_t n, const char* what) {
  if (n < 0 || n >= a.node_count()) {
    throw InputError(std::string(what) + " node " + std::to_string(n) + " is not in 0.." +
                     std::to_string(static_cast<std::int64_t>(a.node_count()) - 1));
  }
}

// Euclidean distance of two cells: the sum of squares is an exact integer
// (coordinates < 2^31), so the one rounding is the square root's.
double distance(std::int64_t ax, std::int64_t ay, std::int64_t bx, std::int64_t by) {
  const std::int64_t dx = ax - bx, dy = ay - by;
  return std::sqrt(static_cast<double>(dx * dx + dy * dy));
}

std::int32_t node_of(const BlockAbstraction& a, const Cell& c, const char* what) {
  if (c.x() < 0 || c.y() < 0 || c.x() >= a.width() || c.y() >= a.height()) {
    throw InputError(std::string(what) + " (" + std::to_string(c.x()) + ", " + std::to_string(c.y()) +
                     ") is outside the " + std::to_string(a.width()) + " x " + std::to_string(a.height()) + " map");
  }
  const std::int32_t n = a.labels()->at(c.x(), c.y());
  if (n < 0) {
    throw InputError(std::string(what) + " (" + std::to_string(c.x()) + ", " + std::to_string(c.y()) +
                     ") is on a blocked cell");
  }
  return n;
}

}  // namespace

CoarseRoute coarse_route(const BlockAbstraction& a, std::int32_t s, std::int32_t g, const Cell& start,
                         const Cell& goal) {
  check_node(a, s, "start");
  check_node(a, g, "goal");
  const auto& reps = a.reps();
  const auto& off = a.adj_offsets();
  const auto& targets = a.adj_targets();
  // The position of node n: the start and goal cells stand for their nodes.
  const auto pos = [&](std::int32_t n) -> std::pair<std::int64_t, std::int64_t> {
    if (n == s) return {start.x(), start.y()};
    if (n == g) return {goal.x(), goal.y()};
    return {reps[2 * static_cast<std::size_t>(n)], reps[2 * static_cast<std::size_t>(n) + 1]};
  };
  // g, parent and open/closed per node in flat arrays (NodeScratch), reused
  // from query to query: a pop costs array reads, not hash-map look-ups.
  const auto lease = a.scratch();
  NodeScratch& sc = *lease;
  sc.begin(static_cast<std::size_t>(a.node_count()));
  const std::uint32_t open_mark = sc.epoch, closed_mark = sc.epoch + 1;
  std::uint32_t* mark = sc.mark.data();
  double* gs = sc.g.data();
  std::int32_t* parent = sc.parent.data();
  using Entry = std::tuple<double, double, std::int32_t>;  // (f, g, node): the smallest first
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
  CoarseRoute out;
  mark[s] = open_mark;
  gs[s] = 0.0;
  parent[s] = -1;
  out.generated = 1;
  open.emplace(distance(start.x(), start.y(), goal.x(), goal.y()), 0.0, s);
  while (!open.empty()) {
    const auto [f, gc, n] = open.top();
    (void)f;
    open.pop();
    ++out.pops;
    if (mark[n] == closed_mark) continue;
    mark[n] = closed_mark;
    if (n == g) {
      for (std::int32_t k = n; k != -1; k = parent[k]) out.nodes.push_back(k);
      std::reverse(out.nodes.begin(), out.nodes.end());
      out.found = true;
      break;
    }
    const auto [px, py] = pos(n);
    for (std::int64_t i = off[static_cast<std::size_t>(n)]; i < off[static_cast<std::size_t>(n) + 1]; ++i) {
      const std::int32_t m = targets[static_cast<std::size_t>(i)];
      const std::uint32_t mm = mark[m];
      if (mm == closed_mark) continue;
      const auto [mx, my] = pos(m);
      const double ng = gc + distance(px, py, mx, my);
      if (mm != open_mark || ng < gs[m]) {
        out.generated += mm != open_mark;
        mark[m] = open_mark;
        gs[m] = ng;
        parent[m] = n;
        open.emplace(ng + distance(mx, my, goal.x(), goal.y()), ng, m);
      }
    }
  }
  return out;
}

CorridorNodes corridor_rings(const BlockAbstraction& a, const std::vector<std::int32_t>& seed, std::int64_t ring) {
  if (ring < 0 || ring > kMaxCorridorRing) {
    throw InputError("corridor ring must be an integer in 0.." + std::to_string(kMaxCorridorRing) + ", got " +
                     std::to_string(ring));
  }
  for (const std::int32_t n : seed) check_node(a, n, "corridor");
  const auto& off = a.adj_offsets();
  const auto& targets = a.adj_targets();
  // The corridor's nodes marked in the scratch (mark == epoch), listed in
  // the order they joined: each ring reads the neighbours of the nodes the
  // last one added (list[lo, hi)); the work does not depend on that order.
  const auto lease = a.scratch();
  NodeScratch& sc = *lease;
  sc.begin(static_cast<std::size_t>(a.node_count()));
  const std::uint32_t in = sc.epoch;
  std::uint32_t* mark = sc.mark.data();
  std::vector<std::int32_t>& nodes = sc.list;
  nodes.clear();
  for (const std::int32_t n : seed) {
    if (mark[n] != in) {
      mark[n] = in;
      nodes.push_back(n);
    }
  }
  CorridorNodes out;
  std::size_t lo = 0;
  for (std::int64_t r = 0; r < ring && lo < nodes.size(); ++r) {
    const std::size_t hi = nodes.size();
    for (std::size_t k = lo; k < hi; ++k) {
      const std::int32_t n = nodes[k];
      const std::int64_t b = off[static_cast<std::size_t>(n)], e = off[static_cast<std::size_t>(n) + 1];
      out.work += e - b;
      for (std::int64_t i = b; i < e; ++i) {
        const std::int32_t m = targets[static_cast<std::size_t>(i)];
        if (mark[m] != in) {
          mark[m] = in;
          nodes.push_back(m);
        }
      }
    }
    lo = hi;
  }
  out.allowed.assign(nodes.begin(), nodes.end());
  std::sort(out.allowed.begin(), out.allowed.end());
  return out;
}

BlockCorridor block_corridor(const BlockAbstraction& a, const Cell& start, const Cell& goal, std::int64_t ring) {
  if (ring < 0 || ring > kMaxCorridorRing) {  // before any work
    throw InputError("corridor ring must be an integer in 0.." + std::to_string(kMaxCorridorRing) + ", got " +
                     std::to_string(ring));
  }
  const std::int32_t s = node_of(a, start, "start");
  const std::int32_t g = node_of(a, goal, "goal");
  const CoarseRoute route = coarse_route(a, s, g, start, goal);
  const std::vector<std::int32_t> seed = route.found ? route.nodes : std::vector<std::int32_t>{s, g};
  CorridorNodes rings = corridor_rings(a, seed, ring);
  BlockCorridor out;
  out.allowed = std::move(rings.allowed);
  out.route_nodes = route.found ? static_cast<std::int64_t>(route.nodes.size()) : 0;
  out.guide_operations = route.pops + rings.work;
  out.route_generated = route.generated;
  return out;
}

SearchResult unreachable_result(const Grid& grid, const Cell& start, const Cell& goal, const SearchOptions& options) {
  check_search_input(grid, start, goal, {}, options);
  SearchResult out;
  out.waypoints = {start, goal};
  out.corridor = true;
  out.heuristic = resolve_heuristic(options);
  return out;
}

}  // namespace mmp
