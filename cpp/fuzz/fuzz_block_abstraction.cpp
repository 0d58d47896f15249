// libFuzzer harness: the block abstraction (mmp/block_abstraction.hpp). The
// fuzz bytes decode into a small grid (at most 64 x 64, any obstacle bits),
// any block size (zero, negative, huge included), any diagonal rule and any
// rep_clearance. Building may only throw mmp::InputError (bad parameters);
// a built abstraction must be consistent: labels -1 exactly on blocked cells,
// every node's cells inside one block, edges sorted (lo < hi) whose portals
// are one legal move apart and labelled lo and hi, a symmetric adjacency, a
// representative in its node, gaps in -1..cap, the counts adding up; the
// grid's cache gives the same object until a cell changes, then a new one.
// Then one block corridor (mmp/coarse_route.hpp) of any start, goal and ring:
// only InputError for a cell outside the map or blocked or a ring out of
// range; else the route (found exactly when a breadth-first search of the
// adjacency joins the two nodes) runs s .. g over edges, and the allowed
// nodes are sorted, distinct, hold the route (ring 0: only the route).
// Last the same query through the one-call CorridorSearcher
// (mmp/corridor_search.hpp): the same route, and a path exactly when the
// route exists (the abstraction's rule is the search's), every step legal.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <vector>

#include "fuzz_common.hpp"
#include "mmp/block_abstraction.hpp"
#include "mmp/coarse_route.hpp"
#include "mmp/corridor_search.hpp"
#include "mmp/errors.hpp"

namespace {

struct Reader {
  const std::uint8_t* data;
  std::size_t size, pos = 0;
  std::uint8_t u8() { return pos < size ? data[pos++] : 0; }
  std::int64_t i64() {
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= std::uint64_t{u8()} << (8 * i);
    return static_cast<std::int64_t>(v);
  }
};

void check(const mmp::Grid& g, const mmp::BlockAbstraction& a) {
  const std::int32_t w = g.width(), h = g.height();
  const std::int64_t block = std::min<std::int64_t>(a.params().block, std::max(w, h));
  const std::int32_t n = a.node_count();
  MMP_FUZZ_CHECK(a.width() == w && a.height() == h && n >= 0);
  std::vector<std::int64_t> block_of(static_cast<std::size_t>(n), -1), cells_of(static_cast<std::size_t>(n), 0);
  std::int64_t free_cells = 0;
  std::int32_t next_new = 0;  // ids appear in order of their first cell
  for (std::int32_t y = 0; y < h; ++y) {
    for (std::int32_t x = 0; x < w; ++x) {
      const std::int32_t l = a.labels()->at(x, y);
      const std::int8_t gap = a.gap()[static_cast<std::size_t>(y) * w + x];
      MMP_FUZZ_CHECK(gap >= -1 && gap <= a.gap_cap());
      if (g.blocked(x, y)) {
        MMP_FUZZ_CHECK(l == -1 && gap == -1);
        continue;
      }
      ++free_cells;
      MMP_FUZZ_CHECK(l >= 0 && l < n && gap >= 0);
      MMP_FUZZ_CHECK(l <= next_new);
      if (l == next_new) ++next_new;
      const std::int64_t b = (y / block) * (w / block + 1) + x / block;
      auto& bo = block_of[static_cast<std::size_t>(l)];
      MMP_FUZZ_CHECK(bo == -1 || bo == b);
      bo = b;
      ++cells_of[static_cast<std::size_t>(l)];
    }
  }
  MMP_FUZZ_CHECK(next_new == n && a.cells_labelled() == free_cells);
  const auto& lo = a.edge_lo();
  const auto& hi = a.edge_hi();
  const auto& portals = a.portals();
  MMP_FUZZ_CHECK(lo.size() == hi.size() && portals.size() == 4 * lo.size());
  for (std::size_t e = 0; e < lo.size(); ++e) {
    MMP_FUZZ_CHECK(lo[e] >= 0 && lo[e] < hi[e] && hi[e] < n);
    if (e > 0) MMP_FUZZ_CHECK(lo[e - 1] < lo[e] || (lo[e - 1] == lo[e] && hi[e - 1] < hi[e]));
    const std::int32_t x0 = portals[4 * e], y0 = portals[4 * e + 1], x1 = portals[4 * e + 2], y1 = portals[4 * e + 3];
    MMP_FUZZ_CHECK(g.in_bounds(x0, y0) && g.in_bounds(x1, y1));
    MMP_FUZZ_CHECK(a.labels()->at(x0, y0) == lo[e] && a.labels()->at(x1, y1) == hi[e]);
    const std::int32_t dx = std::abs(x1 - x0), dy = std::abs(y1 - y0);
    MMP_FUZZ_CHECK(dx <= 1 && dy <= 1 && dx + dy > 0);
    if (dx + dy == 2) {
      MMP_FUZZ_CHECK(a.params().diagonal != mmp::Diagonal::Never);
      if (a.params().diagonal == mmp::Diagonal::NoCornerCut) {
        MMP_FUZZ_CHECK(!g.blocked(x1, y0) && !g.blocked(x0, y1));
      }
    }
    MMP_FUZZ_CHECK(a.find_edge(lo[e], hi[e]) == static_cast<std::int64_t>(e));
  }
  MMP_FUZZ_CHECK(a.build_operations() == free_cells + static_cast<std::int64_t>(lo.size()));
  const auto& off = a.adj_offsets();
  const auto& tg = a.adj_targets();
  MMP_FUZZ_CHECK(off.size() == static_cast<std::size_t>(n) + 1 && off.front() == 0);
  MMP_FUZZ_CHECK(off.back() == static_cast<std::int64_t>(tg.size()) && tg.size() == 2 * lo.size());
  for (std::int32_t u = 0; u < n; ++u) {
    for (std::int64_t k = off[static_cast<std::size_t>(u)]; k < off[static_cast<std::size_t>(u) + 1]; ++k) {
      const std::int32_t v = tg[static_cast<std::size_t>(k)];
      MMP_FUZZ_CHECK(v >= 0 && v < n && v != u);
      if (k > off[static_cast<std::size_t>(u)]) MMP_FUZZ_CHECK(tg[static_cast<std::size_t>(k) - 1] < v);
      MMP_FUZZ_CHECK(a.find_edge(std::min(u, v), std::max(u, v)) >= 0);
    }
    const std::int32_t rx = a.reps()[2 * static_cast<std::size_t>(u)],
                       ry = a.reps()[2 * static_cast<std::size_t>(u) + 1];
    MMP_FUZZ_CHECK(g.in_bounds(rx, ry) && a.labels()->at(rx, ry) == u);
  }
  MMP_FUZZ_CHECK(a.matches(g));
}

// Whether nodes s and g are joined in the adjacency (plain breadth first).
bool joined(const mmp::BlockAbstraction& a, std::int32_t s, std::int32_t g) {
  std::vector<char> seen(static_cast<std::size_t>(a.node_count()), 0);
  std::vector<std::int32_t> todo{s};
  seen[static_cast<std::size_t>(s)] = 1;
  while (!todo.empty()) {
    const std::int32_t u = todo.back();
    todo.pop_back();
    if (u == g) return true;
    for (std::int64_t k = a.adj_offsets()[static_cast<std::size_t>(u)];
         k < a.adj_offsets()[static_cast<std::size_t>(u) + 1]; ++k) {
      const std::int32_t v = a.adj_targets()[static_cast<std::size_t>(k)];
      if (!seen[static_cast<std::size_t>(v)]) {
        seen[static_cast<std::size_t>(v)] = 1;
        todo.push_back(v);
      }
    }
  }
  return false;
}

// A path of legal steps under `rule` from start to goal over free cells.
void check_path(const mmp::Grid& g, const std::vector<mmp::Cell>& path, const mmp::Cell& start, const mmp::Cell& goal,
                mmp::Diagonal rule) {
  MMP_FUZZ_CHECK(!path.empty() && path.front() == start && path.back() == goal);
  for (std::size_t i = 0; i < path.size(); ++i) {
    MMP_FUZZ_CHECK(g.in_bounds(path[i]) && !g.blocked(path[i]));
    if (i == 0) continue;
    const std::int32_t dx = std::abs(path[i].x() - path[i - 1].x()), dy = std::abs(path[i].y() - path[i - 1].y());
    MMP_FUZZ_CHECK(dx <= 1 && dy <= 1 && dx + dy > 0);
    if (dx + dy == 2) {
      MMP_FUZZ_CHECK(rule != mmp::Diagonal::Never);
      if (rule == mmp::Diagonal::NoCornerCut) {
        MMP_FUZZ_CHECK(!g.blocked(path[i].x(), path[i - 1].y()) && !g.blocked(path[i - 1].x(), path[i].y()));
      }
    }
  }
}

void check_corridor(const mmp::Grid& g, const mmp::BlockAbstraction& a, Reader& in) {
  // Cells of the map, or one step past its edge.
  const std::int32_t sx = in.u8() % (g.width() + 1) - 1, sy = in.u8() % (g.height() + 1);
  const std::int32_t gx = in.u8() % (g.width() + 1), gy = in.u8() % (g.height() + 1) - 1;
  const mmp::Cell start(sx, sy), goal(gx, gy);
  const std::uint8_t rs = in.u8();
  const std::int64_t ring = rs < 240 ? rs % 4 : in.i64();
  const bool bad = !g.in_bounds(start) || !g.in_bounds(goal) || g.blocked(start) || g.blocked(goal) || ring < 0 ||
                   ring > mmp::kMaxCorridorRing;
  mmp::BlockCorridor c;
  try {
    c = mmp::block_corridor(a, start, goal, ring);
  } catch (const mmp::InputError&) {
    MMP_FUZZ_CHECK(bad);
    return;
  }
  MMP_FUZZ_CHECK(!bad);
  const std::int32_t s = a.labels()->at(start.x(), start.y()), t = a.labels()->at(goal.x(), goal.y());
  const mmp::CoarseRoute r = mmp::coarse_route(a, s, t, start, goal);
  MMP_FUZZ_CHECK(r.found == joined(a, s, t));
  MMP_FUZZ_CHECK(c.route_nodes == static_cast<std::int64_t>(r.nodes.size()));
  MMP_FUZZ_CHECK(r.pops >= c.route_nodes && r.generated >= 1 && r.generated <= a.node_count());
  MMP_FUZZ_CHECK(c.guide_operations >= r.pops);
  if (r.found) {
    MMP_FUZZ_CHECK(r.nodes.front() == s && r.nodes.back() == t);
    for (std::size_t i = 1; i < r.nodes.size(); ++i) {
      MMP_FUZZ_CHECK(a.find_edge(std::min(r.nodes[i - 1], r.nodes[i]), std::max(r.nodes[i - 1], r.nodes[i])) >= 0);
    }
  }
  for (std::size_t i = 0; i < c.allowed.size(); ++i) {
    MMP_FUZZ_CHECK(c.allowed[i] >= 0 && c.allowed[i] < a.node_count());
    if (i > 0) MMP_FUZZ_CHECK(c.allowed[i - 1] < c.allowed[i]);
  }
  std::vector<std::int32_t> seed = r.found ? r.nodes : std::vector<std::int32_t>{s, t};
  std::sort(seed.begin(), seed.end());
  seed.erase(std::unique(seed.begin(), seed.end()), seed.end());
  MMP_FUZZ_CHECK(std::includes(c.allowed.begin(), c.allowed.end(), seed.begin(), seed.end()));
  if (ring == 0) MMP_FUZZ_CHECK(c.allowed == seed && c.guide_operations == r.pops);
  if (a.params().block > mmp::kMaxCorridorBlock) return;  // a CorridorSpec refuses it
  mmp::SearchOptions options;
  options.diagonal = a.params().diagonal;
  mmp::CorridorSearcher searcher(g, mmp::CorridorSpec{ring, a.params().block, a.params().rep_clearance}, options);
  const mmp::CorridorSearchResult one = searcher.search(start, goal);
  MMP_FUZZ_CHECK(one.route_nodes == c.route_nodes && one.found == r.found);
  if (one.found) check_path(g, one.path, start, goal, options.diagonal);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader in{data, size};
  const std::int32_t w = 1 + in.u8() % 64, h = 1 + in.u8() % 64;
  const std::uint8_t density = in.u8();
  mmp::Grid grid(w, h);
  for (std::int32_t y = 0; y < h; ++y)
    for (std::int32_t x = 0; x < w; ++x)
      if (in.u8() < density) grid.set_blocked(x, y);
  mmp::BlockAbstractionParams p;
  const std::uint8_t sel = in.u8();
  p.block = sel < 224 ? 1 + sel % 40 : in.i64();  // mostly small, sometimes any int64
  p.diagonal = static_cast<mmp::Diagonal>(in.u8() % 3);
  const std::uint8_t rc = in.u8();
  p.rep_clearance = rc < 240 ? rc % 6 : in.i64();
  std::shared_ptr<const mmp::BlockAbstraction> a;
  try {
    a = mmp::block_abstraction_of(grid, p);
  } catch (const mmp::InputError&) {
    MMP_FUZZ_CHECK(p.block < 1 || p.rep_clearance < 0 || p.rep_clearance > mmp::BlockAbstraction::kMaxRepClearance);
    return 0;
  }
  MMP_FUZZ_CHECK(p.block >= 1 && p.rep_clearance >= 0);
  check(grid, *a);
  check_corridor(grid, *a, in);
  MMP_FUZZ_CHECK(mmp::block_abstraction_of(grid, p) == a);
  // Flip one cell in place (as the binding's occupancy view writes): the
  // cache builds again, and the old one stays whole.
  const std::int32_t fx = in.u8() % w, fy = in.u8() % h;
  std::uint8_t& cell = grid.padded_mutable()[grid.index(fx, fy)];
  cell = cell == mmp::kFree ? mmp::kBlocked : mmp::kFree;
  const auto b = mmp::block_abstraction_of(grid, p);
  MMP_FUZZ_CHECK(b != a && !a->matches(grid));
  check(grid, *b);
  return 0;
}
