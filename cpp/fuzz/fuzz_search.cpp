// libFuzzer harness: the search entry. The fuzz bytes decode into a small
// grid (at most 64 x 64), start, goal and waypoints anywhere (outside the map
// too), any alpha and weight (NaN, infinities and out-of-range values
// included) and any options. mmp::search may only throw mmp::InputError; a
// found path must be a valid path. Also: segment_free on arbitrary cells and
// make_polygon / make_circle on arbitrary doubles. A corridor (block labels
// of any values, sometimes of another shape than the map, and an allowed
// set) on some inputs: a path found without fallback stays in it, a fallback
// costs the corridor search plus the full one. Costs (a byte per cell:
// +inf, NaN, 0 or 1 .. 31, sometimes all 1) on some inputs: a bad value on a
// free cell is an InputError, a found path avoids every cell costing +inf
// and its cost is its moves' step x entered cost, unit costs change no count.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "fuzz_common.hpp"
#include "mmp/cell_costs.hpp"
#include "mmp/errors.hpp"
#include "mmp/obstacles.hpp"
#include "mmp/search.hpp"

namespace {

class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  std::uint8_t u8() { return pos_ < size_ ? data_[pos_++] : 0; }
  std::int32_t i16() { return static_cast<std::int16_t>(u8() | (u8() << 8)); }
  double f64() {
    std::uint64_t bits = 0;
    for (int i = 0; i < 8; ++i) bits |= std::uint64_t{u8()} << (8 * i);
    double d;
    std::memcpy(&d, &bits, sizeof d);
    return d;
  }
  // Mostly small coordinates near the map (so searches happen), sometimes any int16.
  std::int32_t coord(std::int32_t side) {
    const std::uint8_t sel = u8();
    if (sel < 200) return static_cast<std::int32_t>(sel % (side + 4)) - 2;
    return i16();
  }
  // Mostly an in-range alpha, sometimes any double (NaN, inf, negative, > 1).
  double unit(double lo, double hi) {
    const std::uint8_t sel = u8();
    if (sel < 192) return lo + (hi - lo) * (sel / 191.0);
    return f64();
  }
  // Any double, mostly plain map-sized values.
  double any(std::int32_t side) {
    const std::uint8_t sel = u8();
    if (sel < 192) return (static_cast<int>(u8()) - 32) * (side + 64) / 128.0;
    return f64();
  }
  bool empty() const { return pos_ >= size_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

bool adjacent(const mmp::Cell& a, const mmp::Cell& b) {
  const auto dx = std::abs(a.x() - b.x()), dy = std::abs(a.y() - b.y());
  return dx <= 1 && dy <= 1 && (dx + dy) > 0;
}

void check_result(const mmp::Grid& grid, const mmp::Cell& start, const mmp::Cell& goal, const mmp::SearchOptions& opt,
                  const mmp::SearchResult& r) {
  MMP_FUZZ_CHECK(r.waypoints.size() >= 2);
  MMP_FUZZ_CHECK(r.waypoints.front() == start && r.waypoints.back() == goal);
  MMP_FUZZ_CHECK(r.operations >= r.expansions && r.expansions >= 1);
  MMP_FUZZ_CHECK(r.storage >= 1 && r.storage <= grid.cell_count());
  MMP_FUZZ_CHECK(r.target_switches >= 0 && r.target_switches <= static_cast<std::int64_t>(r.waypoints.size()) - 2);
  if (!r.found) {
    MMP_FUZZ_CHECK(r.path.empty());
    return;
  }
  MMP_FUZZ_CHECK(!r.path.empty());
  MMP_FUZZ_CHECK(r.path.front() == start && r.path.back() == goal);
  double length = 0;
  for (std::size_t i = 0; i < r.path.size(); ++i) {
    const mmp::Cell& c = r.path[i];
    MMP_FUZZ_CHECK(grid.in_bounds(c) && !grid.blocked(c));
    if (i == 0) continue;
    const mmp::Cell& p = r.path[i - 1];
    MMP_FUZZ_CHECK(adjacent(p, c));
    const bool diag = p.x() != c.x() && p.y() != c.y();
    if (diag) {
      MMP_FUZZ_CHECK(opt.diagonal != mmp::Diagonal::Never);
      if (opt.diagonal == mmp::Diagonal::NoCornerCut) {
        MMP_FUZZ_CHECK(!grid.blocked(c.x(), p.y()) && !grid.blocked(p.x(), c.y()));
      }
    }
    length += diag ? std::sqrt(2.0) : 1.0;
  }
  MMP_FUZZ_CHECK(std::abs(length - r.length) < 1e-6 * (1 + length));
  MMP_FUZZ_CHECK(opt.costs || r.cost == r.length);  // every move costs its length
}

// Two runs of one query found the same path at the same cost.
bool same_counts(const mmp::SearchResult& a, const mmp::SearchResult& b) {
  return a.found == b.found && a.path == b.path && a.operations == b.operations && a.storage == b.storage &&
         a.expansions == b.expansions;
}

// A found path with costs: no cell costing +inf (nor a corner cell beside a
// diagonal under no-corner-cut), cost = the sum of step x entered cost.
void check_costs(const mmp::CellCosts& costs, const mmp::SearchOptions& opt, const mmp::SearchResult& r) {
  if (!r.found) return;
  double cost = 0;
  for (std::size_t i = 1; i < r.path.size(); ++i) {
    const mmp::Cell &p = r.path[i - 1], &c = r.path[i];
    MMP_FUZZ_CHECK(!costs.blocks(c.x(), c.y()) && costs.at(c.x(), c.y()) >= 1.0f);
    const bool diag = p.x() != c.x() && p.y() != c.y();
    if (diag && opt.diagonal == mmp::Diagonal::NoCornerCut) {
      MMP_FUZZ_CHECK(!costs.blocks(c.x(), p.y()) && !costs.blocks(p.x(), c.y()));
    }
    cost += (diag ? std::sqrt(2.0) : 1.0) * costs.at(c.x(), c.y());
  }
  MMP_FUZZ_CHECK(std::abs(cost - r.cost) < 1e-6 * (1 + cost));
  MMP_FUZZ_CHECK(r.cost >= r.length * costs.least() * (1 - 1e-9));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Bytes in(data, size);
  const std::int32_t w = 1 + in.u8() % 64, h = 1 + in.u8() % 64;
  const std::uint8_t density = in.u8();
  mmp::Grid grid(w, h);
  // Obstacle bits: one byte per cell, blocked when below the density byte.
  for (std::int32_t y = 0; y < h; ++y)
    for (std::int32_t x = 0; x < w; ++x)
      if ((x + y * 7) % 3 == 0 && in.u8() < density) grid.set_blocked(x, y);

  mmp::SearchOptions opt;
  const std::uint8_t flags = in.u8();
  opt.heuristic = static_cast<mmp::Heuristic>(flags % 3);
  opt.diagonal = static_cast<mmp::Diagonal>((flags / 3) % 3);
  opt.prefer_larger_g = flags & 0x10;
  opt.skip_stale = flags & 0x20;
  opt.switch_on_free_only = flags & 0x40;
  opt.admissible_finish = flags & 0x80;
  const std::uint8_t flags2 = in.u8();
  opt.record_sets = flags2 & 1;
  opt.alpha = in.unit(0.0, 1.0);
  opt.weight = (flags2 & 2) ? in.unit(1.0, 3.0) : 1.0;
  // Compat mode: blocked waypoints stay targets, and the goal is one with none.
  opt.compat = (flags2 & 4) ? mmp::Compat::LlmAstar : mmp::Compat::Off;

  const mmp::Cell start(in.coord(w), in.coord(h));
  const mmp::Cell goal(in.coord(w), in.coord(h));
  std::vector<mmp::Cell> waypoints(in.u8() % 17);
  for (auto& p : waypoints) p = mmp::Cell(in.coord(w), in.coord(h));

  // The corridor: one label byte per cell (-1 = no block, mostly 0..7, now
  // and then a large label), the labels' shape sometimes off by one, and an
  // allowed bit per label 0..7 (others never allowed). make_corridor may
  // refuse an allowed label the labels lack: an InputError, no search.
  const std::uint8_t corridor_sel = in.u8();
  std::shared_ptr<const mmp::Corridor> corridor;
  try {
    if (corridor_sel & 1) {
      const std::int32_t lw = w + ((corridor_sel & 6) == 6 ? 1 : 0), lh = h;
      std::vector<std::int32_t> labels(static_cast<std::size_t>(lw * lh));
      for (auto& l : labels) {
        const std::uint8_t b = in.u8();
        l = b < 16 ? -1 : (b < 250 ? b % 8 : static_cast<std::int32_t>(b) * 4096);
      }
      auto bl = std::make_shared<const mmp::BlockLabels>(lw, lh, labels.data(), lw);
      const std::uint8_t bits = in.u8();
      std::vector<std::int64_t> allowed;
      for (int l = 0; l < 8; ++l)
        if (bits & (1 << l)) allowed.push_back(l);
      if (corridor_sel & 8) allowed.push_back(bl->label_count());  // out of range: refused
      corridor = std::make_shared<const mmp::Corridor>(mmp::make_corridor(bl, allowed));
    }
  } catch (const mmp::InputError&) {
    corridor.reset();
  }

  // The compat filter on any cells: kept ones lie inside the strict interior.
  for (const mmp::Cell& k : mmp::llm_astar_waypoints(grid, {}, {}, start, goal, waypoints).waypoints) {
    MMP_FUZZ_CHECK(k.x() > 1 && k.x() < w - 2 && k.y() > 1 && k.y() < h - 2 && !grid.blocked(k));
  }

  try {
    // Its pools may come from the cache, marked by an earlier input's map of
    // this shape: the result must equal one on fresh pools.
    mmp::Searcher searcher(grid);
    const mmp::SearchResult a = searcher.search(start, goal, waypoints, opt);
    check_result(grid, start, goal, opt, a);
    {
      const std::size_t limit = mmp::set_pool_cache_limit(0);  // `searcher` keeps its pools
      const mmp::SearchResult fresh = mmp::search(grid, start, goal, waypoints, opt);
      mmp::set_pool_cache_limit(limit);
      MMP_FUZZ_CHECK(same_counts(a, fresh) && a.closed_cells == fresh.closed_cells && a.open_cells == fresh.open_cells);
    }
    // The status and g pools are reused across queries: a second run must agree.
    const mmp::SearchResult b = searcher.search(start, goal, waypoints, opt);
    MMP_FUZZ_CHECK(same_counts(a, b));
    if (opt.record_sets) {
      MMP_FUZZ_CHECK(static_cast<std::int64_t>(a.closed_cells.size()) == a.expansions);
    }
    // Past the status byte's 7 epochs (other queries in between), still the same.
    for (int i = 0; i < 8; ++i) searcher.search(goal, start, waypoints, opt);
    const mmp::SearchResult c = searcher.search(start, goal, waypoints, opt);
    MMP_FUZZ_CHECK(same_counts(a, c) && a.closed_cells == c.closed_cells && a.open_cells == c.open_cells);
  } catch (const mmp::InputError&) {
  }

  if (corridor) {
    try {
      mmp::SearchOptions copt = opt;
      copt.corridor = corridor;
      const mmp::SearchResult r = mmp::search(grid, start, goal, waypoints, copt);
      MMP_FUZZ_CHECK(r.corridor && r.corridor_operations >= 1 && r.corridor_operations <= r.operations);
      const mmp::SearchResult plain = mmp::search(grid, start, goal, waypoints, opt);
      if (r.corridor_fallback) {
        MMP_FUZZ_CHECK(r.corridor_refused > 0);
        MMP_FUZZ_CHECK(r.found == plain.found && r.path == plain.path);
        MMP_FUZZ_CHECK(r.operations == r.corridor_operations + plain.operations);
        MMP_FUZZ_CHECK(r.storage > plain.storage);
      } else {
        check_result(grid, start, goal, opt, r);
        MMP_FUZZ_CHECK(r.operations == r.corridor_operations);
        if (r.corridor_refused == 0) MMP_FUZZ_CHECK(same_counts(r, plain));
        for (const mmp::Cell& c : r.path) {
          if (c == start || c == goal) continue;
          const std::int32_t l = corridor->labels->at(c.x(), c.y());
          MMP_FUZZ_CHECK(l >= 0 && corridor->allowed[static_cast<std::size_t>(l)]);
        }
      }
    } catch (const mmp::InputError&) {
    }
  }

  // segment_free on cells anywhere (outside is simply "not free").
  for (int i = 0; i < 2; ++i) {
    const mmp::Cell a(in.coord(w), in.coord(h)), b(in.coord(w), in.coord(h));
    const bool fr = mmp::segment_free(grid, a, b);
    if (fr) MMP_FUZZ_CHECK(grid.in_bounds(a) && grid.in_bounds(b) && !grid.blocked(a) && !grid.blocked(b));
    MMP_FUZZ_CHECK(fr == mmp::segment_free(grid, b, a));  // the supercover is symmetric
  }

  // Shapes with arbitrary doubles: only InputError, cells inside the map.
  try {
    std::vector<Eigen::Vector2d> verts(3 + in.u8() % 6);
    for (auto& v : verts) v = Eigen::Vector2d(in.any(w), in.any(h));
    const mmp::IrregularObstacle ob = mmp::make_polygon(verts, w, h);
    for (const auto& c : ob.cells) MMP_FUZZ_CHECK(grid.in_bounds(c));
    mmp::block_obstacle(grid, ob);
  } catch (const mmp::InputError&) {
  }
  try {
    const Eigen::Vector2d c(in.any(w), in.any(h));
    const mmp::IrregularObstacle ob = mmp::make_circle(c, in.any(w), w, h);
    for (const auto& cell : ob.cells) MMP_FUZZ_CHECK(grid.in_bounds(cell));
  } catch (const mmp::InputError&) {
  }

  // Costs, read last so that the corpus's earlier fields decode as before.
  const std::uint8_t cost_sel = in.u8();
  if (cost_sel & 1) {
    const bool unit = (cost_sel & 2) != 0;
    std::vector<float> values(static_cast<std::size_t>(w * h));
    for (float& v : values) {
      const std::uint8_t b = in.u8();
      v = unit     ? 1.0f
          : b < 8  ? std::numeric_limits<float>::infinity()
          : b < 10 ? std::numeric_limits<float>::quiet_NaN()
          : b < 12 ? 0.0f
                   : 1.0f + static_cast<float>(b - 12) / 8.0f;
    }
    try {
      mmp::SearchOptions kopt = opt;
      kopt.costs = mmp::CellCosts::for_grid(grid, values.data(), w);
      const mmp::SearchResult r = mmp::search(grid, start, goal, waypoints, kopt);
      MMP_FUZZ_CHECK(kopt.compat == mmp::Compat::Off);  // compat refuses costs
      check_result(grid, start, goal, kopt, r);
      check_costs(*kopt.costs, kopt, r);
      if (unit) {
        const mmp::SearchResult plain = mmp::search(grid, start, goal, waypoints, opt);
        MMP_FUZZ_CHECK(same_counts(r, plain) && r.cost == plain.cost && r.length == plain.length);
      }
    } catch (const mmp::InputError&) {
    }
  }
  return 0;
}
