#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "mmp/block_abstraction.hpp"
#include "mmp/cell_costs.hpp"
#include "mmp/coarse_route.hpp"
#include "mmp/corridor_search.hpp"
#include "mmp/errors.hpp"
#include "mmp/grid.hpp"
#include "mmp/search.hpp"

using mmp::Cell;

namespace {

// A seeded random map with the two corners free.
mmp::Grid random_grid(std::uint32_t seed, std::int64_t w, std::int64_t h, double density) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution blocked(density);
  mmp::Grid g(w, h);
  for (std::int64_t y = 0; y < h; ++y)
    for (std::int64_t x = 0; x < w; ++x)
      if (blocked(rng)) g.set_blocked(x, y);
  g.set_blocked(0, 0, false);
  g.set_blocked(w - 1, h - 1, false);
  return g;
}

// The query as the two calls the coarse guide and the search made before the
// one-call searcher: the map's abstraction, the route and its rings, then a
// corridor-restricted search (its full-map fallback included).
mmp::SearchResult two_calls(const mmp::Grid& g, const mmp::CorridorSpec& spec, const mmp::SearchOptions& options,
                            const Cell& s, const Cell& t, std::int64_t* route_nodes) {
  mmp::BlockAbstractionParams p;
  p.block = spec.block;
  p.diagonal = options.diagonal;
  const auto a = mmp::block_abstraction_of(g, p);
  const mmp::BlockCorridor c = mmp::block_corridor(*a, s, t, spec.ring);
  *route_nodes = c.route_nodes;
  if (c.route_nodes == 0) return mmp::unreachable_result(g, s, t, options);
  mmp::SearchOptions o = options;
  const std::vector<std::int64_t> allowed(c.allowed.begin(), c.allowed.end());
  o.corridor = std::make_shared<const mmp::Corridor>(mmp::make_corridor(a->labels(), allowed));
  return mmp::search(g, s, t, {}, o);
}

}  // namespace

TEST_CASE("corridor searcher: the counts of the two calls it replaces, on random maps and every rule") {
  const mmp::Diagonal rules[] = {mmp::Diagonal::Always, mmp::Diagonal::NoCornerCut, mmp::Diagonal::Never};
  int searched = 0, unreachable = 0, fallbacks = 0;
  for (std::uint32_t seed = 1; seed <= 24; ++seed) {
    const mmp::Grid g = random_grid(seed, 40 + seed, 30 + 2 * seed, 0.2 + 0.01 * seed);
    const Cell s(0, 0), t(g.width() - 1, g.height() - 1);
    for (const mmp::Diagonal rule : rules) {
      mmp::SearchOptions o;
      o.diagonal = rule;
      o.weight = 1.0 + 0.1 * (seed % 4);
      const mmp::CorridorSpec spec{static_cast<std::int64_t>(seed % 3), static_cast<std::int64_t>(2 + seed % 4), 0};
      mmp::CorridorSearcher cs(g, spec, o);
      const mmp::CorridorSearchResult one = cs.search(s, t);
      std::int64_t route_nodes = -1;
      const mmp::SearchResult two = two_calls(g, spec, o, s, t, &route_nodes);
      CHECK(one.found == two.found);
      CHECK(one.operations == two.operations);
      CHECK(one.storage == two.storage);
      CHECK(one.path == two.path);
      CHECK(one.corridor_fallback == two.corridor_fallback);
      CHECK(one.route_nodes == route_nodes);
      // Completeness against plain A* (weight 1: optimal): the fallback searches the
      // whole map, so a path exists exactly when A* finds one, and none is shorter.
      mmp::SearchOptions plain = o;
      plain.weight = 1.0;
      const mmp::SearchResult astar = mmp::search(g, s, t, {}, plain);
      CHECK(one.found == astar.found);
      if (astar.found) CHECK(one.length >= astar.length - 1e-9 * astar.length);
      if (route_nodes == 0) {
        ++unreachable;
        CHECK(one.operations == 0);
        CHECK(!astar.found);  // no coarse route means no path under the rule
      } else {
        ++searched;
      }
      fallbacks += one.corridor_fallback ? 1 : 0;
    }
  }
  // The maps must exercise both branches, or the test says nothing about one.
  CHECK(searched > 10);
  CHECK(unreachable > 5);
  MESSAGE("searched " << searched << ", unreachable " << unreachable << ", fallbacks " << fallbacks);
}

TEST_CASE("corridor searcher: a wall written between queries is seen") {
  mmp::Grid g(30, 12);
  mmp::SearchOptions o;
  mmp::CorridorSearcher cs(g, mmp::CorridorSpec{0, 3, 0}, o);
  const Cell s(0, 5), t(29, 5);
  const mmp::CorridorSearchResult open = cs.search(s, t);
  REQUIRE(open.found);
  for (std::int64_t y = 0; y < 12; ++y) g.set_blocked(15, y);  // cuts the map in two
  const mmp::CorridorSearchResult cut = cs.search(s, t);
  CHECK(!cut.found);
  CHECK(cut.route_nodes == 0);  // the rebuilt abstraction has no route, nothing is searched
  CHECK(cut.operations == 0);
  g.set_blocked(15, 0, false);  // a door in the top row
  const mmp::CorridorSearchResult door = cs.search(s, t);
  REQUIRE(door.found);
  bool through_door = false;
  for (const Cell& c : door.path) through_door |= (c.x() == 15 && c.y() == 0);
  CHECK(through_door);
}

TEST_CASE("corridor searcher: refusals are InputErrors") {
  mmp::Grid g(20, 20);
  const mmp::SearchOptions o;
  CHECK_THROWS_AS(mmp::CorridorSearcher(g, mmp::CorridorSpec{-1, 3, 0}, o), mmp::InputError);
  CHECK_THROWS_AS(mmp::CorridorSearcher(g, mmp::CorridorSpec{0, 0, 0}, o), mmp::InputError);
  CHECK_THROWS_AS(mmp::CorridorSearcher(g, mmp::CorridorSpec{mmp::kMaxCorridorRing + 1, 3, 0}, o), mmp::InputError);
  CHECK_THROWS_AS(mmp::CorridorSearcher(g, mmp::CorridorSpec{0, mmp::kMaxCorridorBlock + 1, 0}, o), mmp::InputError);
  mmp::CorridorSearcher cs(g, mmp::CorridorSpec{}, o);
  CHECK_THROWS_AS(cs.search(Cell(-1, 0), Cell(5, 5)), mmp::InputError);
  CHECK_THROWS_AS(cs.search(Cell(0, 0), Cell(20, 5)), mmp::InputError);
  // Travel costs set on the grid after the searcher was made: refused per query.
  const std::vector<float> ones(20 * 20, 1.0f);
  g.set_costs(mmp::CellCosts::for_grid(g, ones.data(), 20));
  CHECK_THROWS_WITH_AS(cs.search(Cell(0, 0), Cell(5, 5)),
                       "a corridor search takes no travel costs (its coarse route counts steps)", mmp::InputError);
  CHECK_THROWS_AS(mmp::CorridorSearcher(g, mmp::CorridorSpec{}, o), mmp::InputError);
}
