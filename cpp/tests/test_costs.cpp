#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "mmp/cell_costs.hpp"
#include "mmp/errors.hpp"
#include "mmp/search.hpp"

using mmp::Cell;
using mmp::Grid;

// Costs (docs/design.md section 5.9): a move costs its step length times the
// cost of the cell it enters; +inf blocks. Expected figures worked out by hand.

namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();
std::shared_ptr<const mmp::CellCosts> costs_of(const Grid& g, const std::vector<float>& values) {
  return mmp::CellCosts::for_grid(g, values.data(), g.width());
}
mmp::SearchOptions with_costs(std::shared_ptr<const mmp::CellCosts> c) {
  mmp::SearchOptions o;
  o.costs = std::move(c);
  return o;
}
}  // namespace

TEST_CASE("costs: a row of rising costs sums the entered cells") {
  // (0,0) -> (4,0) on a 5 x 1 row: enters cells costing 2, 3, 4, 5.
  Grid g(5, 1);
  const auto r = mmp::search(g, Cell(0, 0), Cell(4, 0), {}, with_costs(costs_of(g, {1, 2, 3, 4, 5})));
  REQUIRE(r.found);
  CHECK(r.cost == 14.0);
  CHECK(r.length == 4.0);
}

TEST_CASE("costs: a dear centre is walked round diagonally") {
  // 3 x 3, centre 10: straight (0,1) -> (1,1) -> (2,1) costs 10 + 1; round by
  // (1,0) or (1,2) costs 2 sqrt 2.
  Grid g(3, 3);
  const auto r = mmp::search(g, Cell(0, 1), Cell(2, 1), {}, with_costs(costs_of(g, {1, 1, 1, 1, 10, 1, 1, 1, 1})));
  REQUIRE(r.found);
  REQUIRE(r.path.size() == 3);
  CHECK(r.path[1].x() == 1);
  CHECK(r.path[1].y() != 1);
  CHECK(r.cost == doctest::Approx(2 * std::sqrt(2.0)));
}

TEST_CASE("costs: inf blocks the cell, for moves and for the corner rule") {
  Grid g(3, 3);
  const auto c = costs_of(g, {1, 1, 1, 1, kInf, 1, 1, 1, 1});
  mmp::SearchOptions o = with_costs(c);
  const auto always = mmp::search(g, Cell(0, 0), Cell(2, 2), {}, o);
  CHECK(always.cost == doctest::Approx(2 + std::sqrt(2.0)));  // side, diagonal past the centre, side
  o.diagonal = mmp::Diagonal::NoCornerCut;
  const auto no_cut = mmp::search(g, Cell(0, 0), Cell(2, 2), {}, o);
  CHECK(no_cut.cost == 4.0);  // the diagonals all touch the centre: round the edge
  CHECK_THROWS_AS(mmp::search(g, Cell(1, 1), Cell(2, 2), {}, o), mmp::InputError);
  // A waypoint on an inf cell is dropped, as one on a blocked cell.
  const auto guided = mmp::search(g, Cell(0, 0), Cell(2, 2), {Cell(1, 1)}, o);
  REQUIRE(guided.dropped_waypoints.size() == 1);
  CHECK(guided.waypoints.size() == 2);
}

TEST_CASE("costs: unit costs change no count; uniform 2 scales the heuristic") {
  // The 5 x 3 corridor of test_search.cpp: 3 pops, storage 12 without costs.
  Grid g(5, 3);
  g.block_border();
  const auto plain = mmp::search(g, Cell(1, 1), Cell(3, 1));
  const auto ones = mmp::search(g, Cell(1, 1), Cell(3, 1), {}, with_costs(costs_of(g, std::vector<float>(15, 1.0f))));
  CHECK(ones.operations == plain.operations);
  CHECK(ones.storage == plain.storage);
  CHECK(ones.cost == plain.length);
  CHECK(plain.cost == plain.length);
  // An open 20 x 20 map: costs all 2 give the unit search's counts, twice its cost.
  Grid open(20, 20);
  const auto a = mmp::search(open, Cell(0, 0), Cell(19, 13));
  const auto b =
      mmp::search(open, Cell(0, 0), Cell(19, 13), {}, with_costs(costs_of(open, std::vector<float>(400, 2))));
  CHECK(b.operations == a.operations);
  CHECK(b.path == a.path);
  CHECK(b.cost == 2 * a.length);
}

TEST_CASE("costs: the grid carries them; options override; bad values refused") {
  Grid g(4, 1);
  g.set_blocked(3, 0);
  // A blocked cell's NaN or 0 is read as +inf; a free cell's is refused.
  const auto c = costs_of(g, {1, 3, 2, std::nanf("")});
  CHECK(c->least() == 1.0);
  g.set_costs(c);
  CHECK(mmp::search(g, Cell(0, 0), Cell(2, 0)).cost == 5.0);
  CHECK(mmp::search(g, Cell(0, 0), Cell(2, 0), {}, with_costs(costs_of(g, {1, 1, 1, 0}))).cost == 2.0);
  CHECK_THROWS_AS(costs_of(g, {1, std::nanf(""), 1, 1}), mmp::InputError);
  CHECK_THROWS_AS(costs_of(g, {1, 0.5f, 1, 1}), mmp::InputError);
  CHECK_THROWS_AS(costs_of(g, {-kInf, 1, 1, 1}), mmp::InputError);
  Grid other(2, 2);
  CHECK_THROWS_AS(other.set_costs(c), mmp::InputError);
  mmp::SearchOptions o;
  o.compat = mmp::Compat::LlmAstar;
  CHECK_THROWS_AS(mmp::search(g, Cell(0, 0), Cell(2, 0), {}, o), mmp::InputError);
  o = with_costs(c);
  CHECK_THROWS_AS(mmp::search(other, Cell(0, 0), Cell(1, 1), {}, o), mmp::InputError);
  // A copy shares the costs.
  const Grid copy = g;
  CHECK(copy.costs() == c);
}
