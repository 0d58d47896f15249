#include <doctest/doctest.h>

#include <algorithm>

#include "mmp/errors.hpp"
#include "mmp/obstacles.hpp"

using mmp::Cell;

namespace {
bool has(const std::vector<Cell>& cells, int x, int y) {
  return std::find(cells.begin(), cells.end(), Cell(x, y)) != cells.end();
}
}  // namespace

TEST_CASE("barriers: both ends included, reversed ends normalised, clipped to the map") {
  mmp::Grid g(10, 6);
  mmp::block_horizontal(g, {2, 3, 5});
  CHECK(g.blocked(3, 2));
  CHECK(g.blocked(5, 2));
  CHECK_FALSE(g.blocked(2, 2));
  CHECK_FALSE(g.blocked(6, 2));
  mmp::block_vertical(g, {8, 4, 1});
  for (int y = 1; y <= 4; ++y) CHECK(g.blocked(8, y));
  CHECK_FALSE(g.blocked(8, 0));
  mmp::block_vertical(g, {1, -5, 100});  // clipped, no crash
  for (int y = 0; y < 6; ++y) CHECK(g.blocked(1, y));
  mmp::block_horizontal(g, {99, 0, 5});  // entirely outside: nothing
  CHECK(g.blocked_count() == 3 + 4 + 6);
}

TEST_CASE("circle: conservative rasterisation by distance to the cell square") {
  // r = 0.5 at a cell centre touches the four neighbours only on their edges.
  auto one = mmp::make_circle({5.0, 5.0}, 0.5, 20, 20);
  CHECK(one.cells.size() == 1);
  // r = 0.6 reaches into the 4 edge neighbours but not the diagonals (0.707 away).
  auto plus = mmp::make_circle({5.0, 5.0}, 0.6, 20, 20);
  CHECK(plus.cells.size() == 5);
  CHECK(has(plus.cells, 4, 5));
  CHECK(has(plus.cells, 5, 6));
  CHECK_FALSE(has(plus.cells, 6, 6));
  CHECK(plus.skeleton_horizontal.line == 5);
  CHECK(plus.skeleton_horizontal.from == 4);
  CHECK(plus.skeleton_horizontal.to == 6);
  CHECK(plus.skeleton_vertical.line == 5);
  CHECK(plus.skeleton_vertical.from == 4);
  CHECK(plus.skeleton_vertical.to == 6);
  CHECK_THROWS_AS(mmp::make_circle({5.0, 5.0}, 0.0, 20, 20), mmp::InputError);
  CHECK_THROWS_AS(mmp::make_circle({500.0, 5.0}, 2.0, 20, 20), mmp::InputError);
}

TEST_CASE("polygon: edges on cell boundaries block only the covered cells") {
  auto sq = mmp::make_polygon({{2.5, 2.5}, {4.5, 2.5}, {4.5, 4.5}, {2.5, 4.5}}, 10, 10);
  CHECK(sq.cells.size() == 4);
  CHECK(has(sq.cells, 3, 3));
  CHECK(has(sq.cells, 4, 4));
  CHECK(sq.center.isApprox(Eigen::Vector2d(3.5, 3.5)));
  // Nudging one corner past the boundary pulls in exactly the cell it enters.
  auto nudged = mmp::make_polygon({{2.5, 2.5}, {4.6, 2.4}, {4.5, 4.5}, {2.5, 4.5}}, 10, 10);
  CHECK(has(nudged.cells, 5, 2));
  CHECK(has(nudged.cells, 4, 2));
  CHECK_FALSE(has(nudged.cells, 2, 2));
}

TEST_CASE("polygon: a thin sliver blocks every cell it passes through") {
  // A long thin triangle from (1, 1) to (8, 1.2): every cell (x, 1) for x in 1..8.
  auto sliver = mmp::make_polygon({{1.0, 1.0}, {8.0, 1.1}, {8.0, 1.2}}, 10, 5);
  for (int x = 1; x <= 8; ++x) CHECK(has(sliver.cells, x, 1));
  CHECK_FALSE(has(sliver.cells, 9, 1));
  CHECK_FALSE(has(sliver.cells, 4, 2));
}

TEST_CASE("polygon: validation") {
  CHECK_THROWS_AS(mmp::make_polygon({{1, 1}, {2, 2}}, 10, 10), mmp::InputError);
  CHECK_THROWS_AS(mmp::make_polygon({{1, 1}, {2, NAN}, {3, 1}}, 10, 10), mmp::InputError);
  CHECK_THROWS_AS(mmp::make_polygon({{100, 100}, {101, 100}, {101, 101}}, 10, 10), mmp::InputError);
  // Partly outside: clipped, not an error.
  auto big = mmp::make_polygon({{-5, -5}, {3, -5}, {3, 3}, {-5, 3}}, 10, 10);
  for (const Cell& c : big.cells) CHECK((c.x() >= 0 && c.y() >= 0));
  CHECK(big.cells.size() == 16);
}

TEST_CASE("mask: cells outside the map are clipped, skeleton crosses the centroid") {
  auto m = mmp::make_mask({Cell(2, 2), Cell(3, 2), Cell(4, 2), Cell(3, 1), Cell(3, 3), Cell(50, 50)}, 10, 10);
  CHECK(m.cells.size() == 5);
  CHECK(m.skeleton_horizontal.line == 2);
  CHECK(m.skeleton_horizontal.from == 2);
  CHECK(m.skeleton_horizontal.to == 4);
  CHECK(m.skeleton_vertical.line == 3);
  CHECK(m.skeleton_vertical.from == 1);
  CHECK(m.skeleton_vertical.to == 3);
  CHECK_THROWS_AS(mmp::make_mask({Cell(-1, -1)}, 10, 10), mmp::InputError);
}
