#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "mmp/errors.hpp"
#include "mmp/limits.hpp"
#include "mmp/obstacles.hpp"
#include "mmp/search.hpp"

using mmp::Cell;
using mmp::Grid;

namespace {
Grid bordered(int w, int h) {
  Grid g(w, h);
  g.block_border();
  return g;
}
// Query i of a sequence spread over a 40 x 25 map: most go corner to corner,
// every third is a short one near the top, every third starts near the bottom.
std::pair<Cell, Cell> spread_query(int i) {
  Cell start(2 + i % 5, 2), goal(35, 20 - i % 7);
  if (i % 3 == 1) goal = Cell(4 + i % 4, 3);
  if (i % 3 == 2) start = Cell(36, 22 - i % 2);
  return {start, goal};
}
// Two searches of one query agree in what they found and what it cost.
void check_same_search(const mmp::SearchResult& a, const mmp::SearchResult& b) {
  CHECK(a.operations == b.operations);
  CHECK(a.storage == b.storage);
  CHECK(a.path == b.path);
}
}  // namespace

// The expected numbers in these cases were worked out by hand from the rules
// in docs/design.md section 5 (traces in the comments), not taken from the code.

TEST_CASE("reference A*: a 5 x 3 corridor") {
  // Interior is the single row y = 1, x = 1..3. Expanding (1,1) generates its
  // 8 neighbours (7 border cells + (2,1)); expanding (2,1) adds (3,2), (3,1),
  // (3,0); popping the goal (3,1) ends the search: 3 pops, 1 + 8 + 3 = 12 cells.
  Grid g = bordered(5, 3);
  auto r = mmp::search(g, Cell(1, 1), Cell(3, 1));
  CHECK(r.found);
  CHECK(r.operations == 3);
  CHECK(r.storage == 12);
  CHECK(r.expansions == 3);
  CHECK(r.length == doctest::Approx(2.0));
  REQUIRE(r.path.size() == 3);
  CHECK(r.path[1] == Cell(2, 1));
  CHECK(r.target_switches == 0);
}

TEST_CASE("reference MMP-A*: the switch fires on generation, before the closed check") {
  // 7 x 5 map, interior x 1..5, y 1..3. Start (1,2), goal (5,2), waypoint (3,1), alpha 0.5.
  // Pop 1 (1,2): 8 neighbours generated, none is (3,1). Best f is (2,2): 1 + (3 + sqrt 2).
  // Pop 2 (2,2): its 6th neighbour (3,1) is the target: k = 1, target = goal, OPEN re-keyed
  // with f = g + 1.5 * h. Pop 3 (3,2) f = 5, pop 4 (4,2) f = 4.5, pop 5 the goal.
  // Storage: 1 + 8 + 3 + 3 + 3 = 18.
  Grid g = bordered(7, 5);
  mmp::SearchOptions opt;
  opt.alpha = 0.5;
  auto r = mmp::search(g, Cell(1, 2), Cell(5, 2), {Cell(3, 1)}, opt);
  CHECK(r.found);
  CHECK(r.operations == 5);
  CHECK(r.storage == 18);
  CHECK(r.target_switches == 1);
  REQUIRE(r.switches.size() == 1);
  CHECK(r.switches[0].operation == 2);
  CHECK(r.switches[0].expanded == Cell(2, 2));
  CHECK(r.switches[0].reached == Cell(3, 1));
  CHECK(r.switches[0].k == 1);
  CHECK(r.length == doctest::Approx(4.0));
  REQUIRE(r.waypoints.size() == 3);
  CHECK(r.waypoints[1] == Cell(3, 1));
}

TEST_CASE("decay schedules: weights per decay step, worked by hand") {
  // Targets (0,0) (3,4) (3,10) (9,10): legs 5, 6, 6, total 17; two waypoints.
  const std::vector<Cell> t{Cell(0, 0), Cell(3, 4), Cell(3, 10), Cell(9, 10)};
  const auto per = mmp::waypoint_weights(mmp::Decay::PerSwitch, 0.5, t);
  const auto norm = mmp::waypoint_weights(mmp::Decay::Normalised, 0.5, t);
  const auto prog = mmp::waypoint_weights(mmp::Decay::Progress, 0.5, t);
  REQUIRE(per.size() == 3);
  CHECK(per[0] == 1.0);
  CHECK(per[1] == 0.5);
  CHECK(per[2] == 0.25);
  CHECK(norm[1] == doctest::Approx(0.7071067811865476));
  CHECK(norm[2] == doctest::Approx(0.5));
  CHECK(prog[1] == doctest::Approx(std::pow(0.5, 5.0 / 17.0)));
  CHECK(prog[2] == doctest::Approx(std::pow(0.5, 11.0 / 17.0)));
  CHECK(mmp::parse_decay("normalized") == mmp::Decay::Normalised);
  CHECK_THROWS_AS(mmp::parse_decay("linear"), mmp::InputError);
  // With one waypoint (the corridor query above) normalised is per-switch.
  Grid g = bordered(7, 5);
  mmp::SearchOptions opt;
  opt.alpha = 0.5;
  const auto a = mmp::search(g, Cell(1, 2), Cell(5, 2), {Cell(3, 1)}, opt);
  opt.decay = mmp::Decay::Normalised;
  check_same_search(a, mmp::search(g, Cell(1, 2), Cell(5, 2), {Cell(3, 1)}, opt));
}

TEST_CASE("search modes: fast is the deep-ties bundle, reference the defaults") {
  mmp::SearchOptions o;
  mmp::apply_mode("reference", o);
  CHECK(!o.prefer_larger_g);
  mmp::apply_mode("fast", o);
  CHECK(o.prefer_larger_g);
  CHECK(o.skip_stale);
  mmp::apply_mode("reference", o);  // back to the paper's rules, whatever was set
  CHECK(!o.prefer_larger_g);
  CHECK(!o.skip_stale);
  CHECK_THROWS_AS(mmp::apply_mode("turbo", o), mmp::InputError);
  CHECK(std::string(mmp::kDefaultMode) == "fast");
}

TEST_CASE("heuristic auto: Euclidean under the paper's rules, the move rule's own in fast mode") {
  // An open 40 x 40 interior: corner to corner, 4-connected, Manhattan expands only the
  // cells of one optimal staircase under deep ties, Euclidean far more.
  Grid g = bordered(42, 42);
  const Cell a(1, 1), b(40, 40);
  mmp::SearchOptions o;  // the struct's defaults: reference rules, heuristic Auto
  CHECK(o.heuristic == mmp::Heuristic::Auto);
  o.diagonal = mmp::Diagonal::Never;
  const mmp::SearchResult ref = mmp::search(g, a, b, {}, o);
  CHECK(ref.heuristic == mmp::Heuristic::Euclidean);
  mmp::SearchOptions euclid = o;
  euclid.heuristic = mmp::Heuristic::Euclidean;
  CHECK(mmp::search(g, a, b, {}, euclid).operations == ref.operations);
  mmp::apply_mode("fast", o);
  const mmp::SearchResult fast = mmp::search(g, a, b, {}, o);
  CHECK(fast.heuristic == mmp::Heuristic::Manhattan);
  CHECK(fast.expansions == 79);
  CHECK(fast.length == doctest::Approx(ref.length));
  o.diagonal = mmp::Diagonal::NoCornerCut;
  CHECK(mmp::search(g, a, b, {}, o).heuristic == mmp::Heuristic::Octile);
  o.compat = mmp::Compat::LlmAstar;  // the published code's rule
  CHECK(mmp::search(g, a, b, {}, o).heuristic == mmp::Heuristic::Euclidean);
  CHECK(mmp::resolve_heuristic(mmp::Heuristic::Manhattan, mmp::Diagonal::Always, true) == mmp::Heuristic::Manhattan);
  CHECK(mmp::parse_heuristic("auto") == mmp::Heuristic::Auto);
}

TEST_CASE("a waypoint list with the default options is the paper's MMP-A*") {
  const mmp::SearchOptions d;
  CHECK(d.alpha == mmp::kMmpAstarAlpha);
  CHECK(d.alpha == 0.7);
  CHECK(d.decay == mmp::Decay::PerSwitch);
}

TEST_CASE("bounds: max_operations is exact, a cancelled token stops at once") {
  Grid g = bordered(200, 200);
  mmp::SearchOptions opt;
  opt.diagonal = mmp::Diagonal::Never;
  const auto full = mmp::search(g, Cell(1, 1), Cell(198, 198), {}, opt);
  REQUIRE(full.found);
  REQUIRE(full.operations > 3000);
  for (const std::int64_t limit :
       {std::int64_t{1}, mmp::kPollOperations, mmp::kPollOperations + 1, std::int64_t{2500}}) {
    opt.max_operations = limit;
    const auto r = mmp::search(g, Cell(1, 1), Cell(198, 198), {}, opt);
    CHECK_FALSE(r.found);
    CHECK(r.stopped == mmp::Stop::Operations);
    CHECK(r.operations == limit);
    CHECK(r.path.empty());
  }
  opt.max_operations = full.operations;  // just enough: unchanged
  const auto enough = mmp::search(g, Cell(1, 1), Cell(198, 198), {}, opt);
  CHECK(enough.found);
  CHECK(enough.stopped == mmp::Stop::None);
  CHECK(enough.operations == full.operations);
  opt.max_operations = 0;
  auto token = std::make_shared<mmp::CancelToken>();
  token->cancel();
  opt.cancel = token;
  const auto c = mmp::search(g, Cell(1, 1), Cell(198, 198), {}, opt);
  CHECK(c.stopped == mmp::Stop::Cancelled);
  CHECK(c.operations == 0);
  CHECK(std::string(mmp::to_string(c.stopped)) == "cancelled");
  opt.cancel.reset();
  opt.max_operations = -1;
  CHECK_THROWS_AS(mmp::search(g, Cell(1, 1), Cell(3, 3), {}, opt), mmp::InputError);
  opt.max_operations = 0;
  opt.time_limit = -1.0;
  CHECK_THROWS_AS(mmp::search(g, Cell(1, 1), Cell(3, 3), {}, opt), mmp::InputError);
  opt.time_limit = std::nan("");
  CHECK_THROWS_AS(mmp::search(g, Cell(1, 1), Cell(3, 3), {}, opt), mmp::InputError);
}

TEST_CASE("no waypoints: A*, LLM-A* and MMP-A* are the same search") {
  Grid g = bordered(30, 20);
  mmp::block_vertical(g, {15, 0, 14});
  for (double alpha : {1.0, 0.7, 0.2}) {
    mmp::SearchOptions opt;
    opt.alpha = alpha;
    auto a = mmp::search(g, Cell(3, 3), Cell(27, 4), {}, opt);
    auto b = mmp::search(g, Cell(3, 3), Cell(27, 4));
    check_same_search(a, b);
  }
}

TEST_CASE("waypoints on blocked cells are dropped, outside ones are errors") {
  Grid g = bordered(12, 8);
  mmp::block_vertical(g, {6, 0, 5});
  auto r = mmp::search(g, Cell(2, 2), Cell(9, 2), {Cell(6, 3), Cell(6, 6)});
  CHECK(r.found);
  REQUIRE(r.dropped_waypoints.size() == 1);
  CHECK(r.dropped_waypoints[0] == Cell(6, 3));
  CHECK(r.waypoints.size() == 3);
  CHECK_THROWS_AS(mmp::search(g, Cell(2, 2), Cell(9, 2), {Cell(12, 3)}), mmp::InputError);
}

TEST_CASE("bad queries are input errors") {
  Grid g = bordered(10, 10);
  CHECK_THROWS_AS(mmp::search(g, Cell(-1, 2), Cell(5, 5)), mmp::InputError);
  CHECK_THROWS_AS(mmp::search(g, Cell(2, 2), Cell(10, 5)), mmp::InputError);
  CHECK_THROWS_AS(mmp::search(g, Cell(0, 0), Cell(5, 5)), mmp::InputError);
  mmp::SearchOptions opt;
  for (double alpha : {0.0, -0.5, 1.5, std::nan("")}) {
    opt.alpha = alpha;
    CHECK_THROWS_AS(mmp::search(g, Cell(2, 2), Cell(5, 5), {}, opt), mmp::InputError);
  }
  opt.alpha = 1.0;
  opt.weight = 0.5;
  CHECK_THROWS_AS(mmp::search(g, Cell(2, 2), Cell(5, 5), {}, opt), mmp::InputError);
}

TEST_CASE("unreachable goal: found is false, no crash, search exhausts the region") {
  Grid g = bordered(10, 10);
  mmp::block_vertical(g, {5, 0, 9});
  auto r = mmp::search(g, Cell(2, 2), Cell(8, 8));
  CHECK_FALSE(r.found);
  CHECK(r.path.empty());
  CHECK(r.expansions == 4 * 8);  // every free cell left of the wall
}

TEST_CASE("diagonal policies") {
  // Two blocked cells touching at a corner: (2,1) and (1,2). From (1,1) to (2,2)
  // 'always' squeezes through (length sqrt 2); 'no-corner-cut' and 'never' can't.
  Grid g(4, 4);
  g.set_blocked(2, 1);
  g.set_blocked(1, 2);
  mmp::SearchOptions opt;
  auto always = mmp::search(g, Cell(1, 1), Cell(2, 2), {}, opt);
  CHECK(always.length == doctest::Approx(std::sqrt(2.0)));
  opt.diagonal = mmp::Diagonal::NoCornerCut;
  auto ncc = mmp::search(g, Cell(1, 1), Cell(2, 2), {}, opt);
  CHECK(ncc.found);
  CHECK(ncc.length > 2.0);
  opt.diagonal = mmp::Diagonal::Never;
  auto never = mmp::search(g, Cell(0, 0), Cell(3, 3), {}, opt);
  CHECK(never.length == doctest::Approx(6.0));
  for (std::size_t i = 1; i < never.path.size(); ++i) {
    CHECK((never.path[i] - never.path[i - 1]).cwiseAbs().sum() == 1);
  }
}

TEST_CASE("a Searcher reused across queries gives the same results as fresh ones") {
  // More queries than the status byte has epochs (7), in far-apart corners of
  // the map and with a start == goal query, so stale marks from several
  // epochs back must be cleared correctly when the epoch wraps.
  Grid g = bordered(40, 25);
  mmp::block_horizontal(g, {12, 5, 30});
  mmp::SearchOptions opt;
  opt.record_sets = true;
  mmp::Searcher s(g);
  for (int i = 0; i < 24; ++i) {
    auto [start, goal] = spread_query(i);
    if (i == 10) goal = start;
    CAPTURE(i);
    auto a = s.search(start, goal, {}, opt);
    auto b = mmp::search(g, start, goal, {}, opt);
    check_same_search(a, b);
    CHECK(a.closed_cells == b.closed_cells);
    CHECK(a.open_cells == b.open_cells);
  }
}

TEST_CASE("a Searcher refuses a Grid moved from or replaced after it was made") {
  // A Searcher holds its Grid by reference (search.hpp, "Lifetime").
  Grid g(6, 4);
  mmp::Searcher s(g);
  CHECK(s.search(Cell(0, 0), Cell(5, 3), {}).found);
  g.set_blocked(2, 1);  // cells may change between searches
  CHECK(s.search(Cell(0, 0), Cell(5, 3), {}).found);
  Grid moved(std::move(g));
  CHECK_THROWS_AS(s.search(Cell(0, 0), Cell(5, 3), {}), std::logic_error);
  g = Grid(6, 4);  // another map of the same size in its place: new cells, a new Searcher
  CHECK_THROWS_WITH_AS(s.search(Cell(0, 0), Cell(5, 3), {}), doctest::Contains("keep the Grid alive and in place"),
                       std::logic_error);
  mmp::Searcher fresh(g);
  CHECK(fresh.search(Cell(0, 0), Cell(5, 3), {}).found);
}

TEST_CASE("a Searcher takes the pools a finished one left on a same-shaped map") {
  // Six Searchers in turn on two maps of one shape, four queries each: the
  // pools pass from one to the next with their marks, and the epoch wraps
  // three times, clearing boxes that earlier Searchers (on the other map)
  // recorded. Every result must equal a search on fresh pools.
  Grid a = bordered(40, 25), b = bordered(40, 25);
  mmp::block_horizontal(a, {12, 5, 30});
  mmp::block_vertical(b, {20, 3, 24});
  mmp::SearchOptions opt;
  opt.record_sets = true;
  const std::size_t limit = mmp::set_pool_cache_limit(0);  // off: fresh pools every time
  std::vector<mmp::SearchResult> fresh;
  for (int i = 0; i < 24; ++i) {
    const auto [start, goal] = spread_query(i);
    fresh.push_back(mmp::search((i / 4) % 2 ? b : a, start, goal, {}, opt));
  }
  CHECK(mmp::pool_cache_bytes() == 0);

  mmp::set_pool_cache_limit(mmp::kDefaultPoolCacheBytes);
  const std::size_t one_set = 42 * 27 * 9;  // padded cells x (status byte + 8-byte g)
  for (int r = 0; r < 6; ++r) {
    {
      mmp::Searcher s(r % 2 ? b : a);
      for (int i = 4 * r; i < 4 * r + 4; ++i) {
        const auto [start, goal] = spread_query(i);
        CAPTURE(i);
        const auto got = s.search(start, goal, {}, opt);
        if (r > 0) CHECK(mmp::pool_cache_bytes() == 0);  // taken from the cache
        check_same_search(got, fresh[static_cast<std::size_t>(i)]);
        CHECK(got.closed_cells == fresh[static_cast<std::size_t>(i)].closed_cells);
        CHECK(got.open_cells == fresh[static_cast<std::size_t>(i)].open_cells);
      }
    }
    CHECK(mmp::pool_cache_bytes() == one_set);  // given back
  }

  {
    // Same padded cell count, other stride: the boxes would mean other cells.
    Grid transposed = bordered(25, 40);
    mmp::set_pool_cache_limit(one_set);  // and its own pools will not fit beside them
    mmp::Searcher s(transposed);
    s.search(Cell(2, 2), Cell(20, 35), {}, opt);
    CHECK(mmp::pool_cache_bytes() == one_set);
  }
  CHECK(mmp::pool_cache_bytes() == one_set);  // the newest fit: the old ones went
  mmp::set_pool_cache_limit(mmp::kDefaultPoolCacheBytes);
  // Another shape does not take them; both are kept, then the limit drops the older.
  {
    Grid wider = bordered(41, 25);
    mmp::Searcher s(wider);
    s.search(Cell(2, 2), Cell(38, 22), {}, opt);
    CHECK(mmp::pool_cache_bytes() == one_set);
  }
  const std::size_t wider_set = 43 * 27 * 9;
  CHECK(mmp::pool_cache_bytes() == one_set + wider_set);
  CHECK(mmp::set_pool_cache_limit(wider_set) == mmp::kDefaultPoolCacheBytes);
  CHECK(mmp::pool_cache_bytes() == wider_set);
  mmp::set_pool_cache_limit(one_set - 1);
  CHECK(mmp::pool_cache_bytes() == 0);
  {
    mmp::Searcher s(a);  // too big for the limit: freed, not kept
    s.search(Cell(2, 2), Cell(35, 20), {}, opt);
  }
  CHECK(mmp::pool_cache_bytes() == 0);
  mmp::set_pool_cache_limit(limit);
}

TEST_CASE("batch search equals one-by-one search, any thread count") {
  Grid g = bordered(40, 25);
  mmp::block_vertical(g, {20, 3, 24});
  std::vector<mmp::QuerySpec> qs;
  for (int i = 0; i < 12; ++i) qs.push_back({Cell(2 + i, 2 + i % 5), Cell(37, 22 - i), {Cell(20, 2)}});
  mmp::SearchOptions opt;
  opt.alpha = 0.7;
  for (unsigned threads : {1u, 3u}) {
    auto rs = mmp::search_batch(g, qs, opt, threads);
    REQUIRE(rs.size() == qs.size());
    for (std::size_t i = 0; i < qs.size(); ++i) {
      auto one = mmp::search(g, qs[i].start, qs[i].goal, qs[i].waypoints, opt);
      CHECK(rs[i].operations == one.operations);
      CHECK(rs[i].path == one.path);
    }
  }
  // Many threads handing pools to and from the cache at once, round after
  // round (run under ThreadSanitizer too: no reports).
  const auto first = mmp::search_batch(g, qs, opt, 1);
  for (int round = 0; round < 20; ++round) {
    const auto rs = mmp::search_batch(g, qs, opt, 8);
    for (std::size_t i = 0; i < qs.size(); ++i) check_same_search(rs[i], first[i]);
  }
  qs[5].start = Cell(0, 0);
  CHECK_THROWS_AS(mmp::search_batch(g, qs, opt, 2), mmp::InputError);
}

TEST_CASE("segment_free: corner touches pass, edge crossings do not") {
  Grid g(6, 6);
  g.set_blocked(2, 1);
  g.set_blocked(1, 2);
  CHECK(mmp::segment_free(g, Cell(1, 1), Cell(2, 2)));  // exactly through the shared corner
  CHECK(mmp::segment_free(g, Cell(0, 0), Cell(5, 5)));
  CHECK_FALSE(mmp::segment_free(g, Cell(0, 1), Cell(3, 1)));
  CHECK_FALSE(mmp::segment_free(g, Cell(0, 0), Cell(4, 2)));  // passes through (2,1)'s square
  CHECK(mmp::segment_free(g, Cell(3, 0), Cell(3, 5)));
}

// ------------------------------------------------------------------ rekeys and the block corridor

TEST_CASE("rekeys: the OPEN entries rewritten at a switch, beside operations") {
  // The switch case above. Pop 1 (1,2) generates five free cells: (1,3) (2,3)
  // (2,2) (2,1) (1,1); (2,2) is the next pop, four stay in OPEN. Pop 2 (2,2)
  // adds (3,3) and (3,2), then meets the target (3,1): six entries are
  // re-keyed, and the count of pops (5) is unchanged.
  Grid g = bordered(7, 5);
  mmp::SearchOptions opt;
  opt.alpha = 0.5;
  auto r = mmp::search(g, Cell(1, 2), Cell(5, 2), {Cell(3, 1)}, opt);
  CHECK(r.rekeys == 6);
  CHECK(r.operations == 5);
  CHECK(mmp::search(g, Cell(1, 2), Cell(5, 2)).rekeys == 0);  // no waypoint, no switch
}

namespace {
// Labels of the 7 x 5 map: column 3 is block 1, every other cell block 0.
std::shared_ptr<const mmp::BlockLabels> column_labels() {
  std::vector<std::int32_t> labels(7 * 5, 0);
  for (int y = 0; y < 5; ++y) labels[static_cast<std::size_t>(y * 7 + 3)] = 1;
  return std::make_shared<const mmp::BlockLabels>(7, 5, labels.data(), 7);
}
}  // namespace

TEST_CASE("corridor cut: the full map is searched and the query pays for both") {
  // Start (1,2), goal (5,2) on the 7 x 5 bordered map; only block 0 allowed,
  // so column 3 is a wall for the corridor search. It expands the six free
  // cells of columns 1-2 (every one one step from the start: no stale pops)
  // and generates start + 8 + (2,0) (1,0) + (2,4) (1,4) + (0,0) + (0,4) = 15
  // cells. The full search then goes along row 2: 5 pops, 18 cells.
  Grid g = bordered(7, 5);
  mmp::SearchOptions opt;
  opt.corridor = std::make_shared<const mmp::Corridor>(mmp::make_corridor(column_labels(), {0}));
  auto r = mmp::search(g, Cell(1, 2), Cell(5, 2), {}, opt);
  CHECK(r.found);
  CHECK(r.corridor);
  CHECK(r.corridor_fallback);
  CHECK(r.corridor_operations == 6);
  CHECK(r.operations == 6 + 5);
  CHECK(r.storage == 15 + 18);
  CHECK(r.expansions == 6 + 5);
  CHECK(r.length == doctest::Approx(4.0));
  // Both blocks allowed: the plain search exactly, no fallback.
  opt.corridor = std::make_shared<const mmp::Corridor>(mmp::make_corridor(column_labels(), {0, 1, 1}));
  auto all = mmp::search(g, Cell(1, 2), Cell(5, 2), {}, opt);
  check_same_search(all, mmp::search(g, Cell(1, 2), Cell(5, 2)));
  CHECK(all.corridor);
  CHECK_FALSE(all.corridor_fallback);
  CHECK(all.corridor_operations == 5);
}

TEST_CASE("corridor: start and goal are always allowed, the path stays in the corridor") {
  // Open 9 x 3 map: row 1 is block 0, rows 0 and 2 block 1. Only block 1 is
  // allowed; start (0,1) and goal (8,1) lie in block 0 and are searched from
  // and to all the same. The path leaves row 1 at once and comes back at the
  // end: (0,1) (1,0) .. (7,0) (8,1) or its mirror, length 6 + 2 sqrt 2.
  Grid g(9, 3);
  std::vector<std::int32_t> labels(9 * 3, 1);
  for (int x = 0; x < 9; ++x) labels[static_cast<std::size_t>(9 + x)] = 0;
  auto bl = std::make_shared<const mmp::BlockLabels>(9, 3, labels.data(), 9);
  mmp::SearchOptions opt;
  opt.corridor = std::make_shared<const mmp::Corridor>(mmp::make_corridor(bl, {1}));
  auto r = mmp::search(g, Cell(0, 1), Cell(8, 1), {}, opt);
  CHECK(r.found);
  CHECK_FALSE(r.corridor_fallback);
  CHECK(r.length == doctest::Approx(6.0 + 2.0 * std::sqrt(2.0)));
  for (std::size_t i = 1; i + 1 < r.path.size(); ++i) CHECK(r.path[i].y() != 1);
}

TEST_CASE("corridor: bad labels and allowed sets are input errors") {
  std::vector<std::int32_t> labels(7 * 5, 0);
  CHECK_THROWS_AS(mmp::BlockLabels(0, 5, labels.data(), 7), mmp::InputError);
  CHECK_THROWS_AS(mmp::BlockLabels(7, 5, nullptr, 7), mmp::InputError);
  labels[4] = static_cast<std::int32_t>(mmp::limits::kMaxCells);
  CHECK_THROWS_AS(mmp::BlockLabels(7, 5, labels.data(), 7), mmp::InputError);
  labels[4] = -5;  // no block
  auto bl = std::make_shared<const mmp::BlockLabels>(7, 5, labels.data(), 7);
  CHECK(bl->label_count() == 1);
  CHECK(bl->at(4, 0) == -1);
  CHECK_THROWS_AS(mmp::make_corridor(bl, {1}), mmp::InputError);
  CHECK_THROWS_AS(mmp::make_corridor(bl, {-1}), mmp::InputError);
  CHECK_THROWS_AS(mmp::make_corridor(nullptr, {0}), mmp::InputError);
  // Labels of another shape than the map.
  Grid g = bordered(8, 5);
  mmp::SearchOptions opt;
  opt.corridor = std::make_shared<const mmp::Corridor>(mmp::make_corridor(bl, {0}));
  CHECK_THROWS_AS(mmp::search(g, Cell(1, 1), Cell(3, 3), {}, opt), mmp::InputError);
  // A hand-made corridor whose bitset does not cover the labels.
  mmp::Corridor short_bits{bl, {}};
  opt.corridor = std::make_shared<const mmp::Corridor>(short_bits);
  Grid g7 = bordered(7, 5);
  CHECK_THROWS_AS(mmp::search(g7, Cell(1, 1), Cell(3, 3), {}, opt), mmp::InputError);
}
