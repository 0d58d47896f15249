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

namespace {
// The definition, cell by cell (slow on purpose): the open cell square meets
// the polygon iff its centre is inside (even-odd) or an edge passes through it.
bool ref_inside(const std::vector<Eigen::Vector2d>& p, double px, double py) {
  bool in = false;
  for (std::size_t i = 0, j = p.size() - 1; i < p.size(); j = i++) {
    if ((p[i].y() > py) != (p[j].y() > py)) {
      const double x = p[i].x() + (py - p[i].y()) * (p[j].x() - p[i].x()) / (p[j].y() - p[i].y());
      if (px < x) in = !in;
    }
  }
  return in;
}
bool ref_edge_meets(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double cx, double cy) {
  double lo = -1e300, hi = 1e300;
  for (int k = 0; k < 2; ++k) {
    const double c = k == 0 ? cx : cy, d = b[k] - a[k];
    if (d == 0) {
      if (!(c - 0.5 < a[k] && a[k] < c + 0.5)) return false;
      continue;
    }
    double t0 = (c - 0.5 - a[k]) / d, t1 = (c + 0.5 - a[k]) / d;
    if (t0 > t1) std::swap(t0, t1);
    lo = std::max(lo, t0);
    hi = std::min(hi, t1);
  }
  return lo < hi && lo < 1 && hi > 0;
}
}  // namespace

TEST_CASE("polygon: fast rasterisation equals the cell-by-cell definition on random polygons") {
  std::uint64_t state = 12345;
  const auto rnd = [&]() {  // xorshift, deterministic
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return static_cast<double>(state % 1000000) / 1000000.0;
  };
  int compared = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 3 + static_cast<int>(rnd() * 10);
    std::vector<Eigen::Vector2d> v;
    for (int i = 0; i < n; ++i) v.emplace_back(-3 + 26 * rnd(), -3 + 26 * rnd());
    if (trial % 5 == 0) v[1] = Eigen::Vector2d(std::round(v[1].x()) + 0.5, v[0].y());  // edges on boundaries too
    mmp::IrregularObstacle ob;
    try {
      ob = mmp::make_polygon(v, 20, 20);
    } catch (const mmp::InputError&) {
      continue;  // covers no cell of the map
    }
    std::vector<Cell> expected;
    for (int y = 0; y < 20; ++y) {
      for (int x = 0; x < 20; ++x) {
        bool hit = ref_inside(v, x, y);
        for (int i = 0; i < n && !hit; ++i) hit = ref_edge_meets(v[i], v[(i + 1) % n], x, y);
        if (hit) expected.push_back(Cell(x, y));
      }
    }
    CHECK(ob.cells == expected);
    ++compared;
  }
  CHECK(compared > 250);
}
