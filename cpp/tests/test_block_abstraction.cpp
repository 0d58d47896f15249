#include <doctest/doctest.h>

#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "mmp/block_abstraction.hpp"
#include "mmp/errors.hpp"
#include "mmp/grid.hpp"

using mmp::BlockAbstraction;
using mmp::BlockAbstractionParams;
using mmp::Diagonal;
using mmp::Grid;

namespace {

// '#' blocked, '.' free; rows top (y 0) to bottom.
Grid grid_of(const std::vector<std::string>& rows) {
  Grid g(static_cast<std::int64_t>(rows[0].size()), static_cast<std::int64_t>(rows.size()));
  for (std::size_t y = 0; y < rows.size(); ++y)
    for (std::size_t x = 0; x < rows[y].size(); ++x)
      if (rows[y][x] == '#') g.set_blocked(static_cast<std::int64_t>(x), static_cast<std::int64_t>(y));
  return g;
}

BlockAbstractionParams params(std::int64_t block, Diagonal d = Diagonal::Always, std::int64_t rep_clearance = 0) {
  BlockAbstractionParams p;
  p.block = block;
  p.diagonal = d;
  p.rep_clearance = rep_clearance;
  return p;
}

std::vector<std::int32_t> row_labels(const BlockAbstraction& a, std::int32_t y) {
  std::vector<std::int32_t> out;
  for (std::int32_t x = 0; x < a.width(); ++x) out.push_back(a.labels()->at(x, y));
  return out;
}

}  // namespace

TEST_CASE("block abstraction: a wall inside a block splits it, nodes follow their first cells") {
  const Grid g = grid_of({".#....", ".#....", ".#...."});
  const BlockAbstraction a(g, params(3));
  CHECK(a.node_count() == 3);
  for (std::int32_t y = 0; y < 3; ++y) CHECK(row_labels(a, y) == std::vector<std::int32_t>{0, -1, 1, 2, 2, 2});
  CHECK(a.cells_labelled() == 15);
  // Node 1 (x 2) touches node 2 (x 3); node 0 is cut off by the wall.
  CHECK(a.edge_lo() == std::vector<std::int32_t>{1});
  CHECK(a.edge_hi() == std::vector<std::int32_t>{2});
  CHECK(a.build_operations() == 15 + 1);
  CHECK(a.find_edge(1, 2) == 0);
  CHECK(a.find_edge(0, 1) == -1);
  CHECK(a.labels()->label_count() == 3);
}

TEST_CASE("block abstraction: the diagonal rule decides corner-touching cells") {
  const Grid g = grid_of({".#", "#."});
  CHECK(BlockAbstraction(g, params(2, Diagonal::Always)).node_count() == 1);
  CHECK(BlockAbstraction(g, params(2, Diagonal::NoCornerCut)).node_count() == 2);
  CHECK(BlockAbstraction(g, params(2, Diagonal::Never)).node_count() == 2);
  // One-cell blocks: the diagonal crossing is an edge only under 'always'.
  CHECK(BlockAbstraction(g, params(1, Diagonal::Always)).edge_count() == 1);
  CHECK(BlockAbstraction(g, params(1, Diagonal::NoCornerCut)).edge_count() == 0);
  CHECK(BlockAbstraction(g, params(1, Diagonal::Never)).edge_count() == 0);
  const BlockAbstraction a(g, params(1, Diagonal::Always));
  CHECK(a.portals() == std::vector<std::int32_t>{0, 0, 1, 1});
}

TEST_CASE("block abstraction: the portal is the most open crossing") {
  // Blocks of 3 side by side; the wall at x 2 is open at y 1 only.
  const Grid g = grid_of({"..#...", "......", "..#..."});
  const BlockAbstraction a(g, params(3));
  CHECK(a.node_count() == 2);
  CHECK(a.portals() == std::vector<std::int32_t>{2, 1, 3, 1});
  // A 1 x 5 corridor in blocks of 2 (the last one a single cell): three
  // nodes in a chain, each portal the one crossing.
  const Grid line = grid_of({"....."});
  const BlockAbstraction b(line, params(2, Diagonal::Never));
  CHECK(b.node_count() == 3);
  CHECK(b.edge_lo() == std::vector<std::int32_t>{0, 1});
  CHECK(b.edge_hi() == std::vector<std::int32_t>{1, 2});
  CHECK(b.portals() == std::vector<std::int32_t>{1, 0, 2, 0, 3, 0, 4, 0});
  CHECK(b.adj_offsets() == std::vector<std::int64_t>{0, 1, 3, 4});
  CHECK(b.adj_targets() == std::vector<std::int32_t>{1, 0, 2, 1});
}

TEST_CASE("block abstraction: gap and representatives") {
  // 7 x 7 open map: the Chebyshev gap to the map edge is min(x, y, 6 - x, 6 - y), capped.
  const Grid g(7, 7);
  const BlockAbstraction a(g, params(7, Diagonal::Always, 2));
  CHECK(a.gap_cap() == 2);
  for (std::int32_t y = 0; y < 7; ++y)
    for (std::int32_t x = 0; x < 7; ++x) {
      const std::int32_t d = std::min(std::min(x, y), std::min(6 - x, 6 - y));
      CHECK(a.gap()[static_cast<std::size_t>(y * 7 + x)] == std::min(d, 2));
    }
  CHECK(a.reps() == std::vector<std::int32_t>{3, 3});
  // Centroid on a blocked cell: the nearest free cells tie, smaller y wins, then smaller x.
  const Grid ring = grid_of({"...", ".#.", "..."});
  const BlockAbstraction b(ring, params(3));
  CHECK(b.reps() == std::vector<std::int32_t>{1, 0});
  CHECK(b.gap()[4] == -1);
}

TEST_CASE("block abstraction: bad parameters are input errors") {
  const Grid g(4, 4);
  CHECK_THROWS_AS(BlockAbstraction(g, params(0)), mmp::InputError);
  CHECK_THROWS_AS(BlockAbstraction(g, params(-3)), mmp::InputError);
  CHECK_THROWS_AS(BlockAbstraction(g, params(2, Diagonal::Always, -1)), mmp::InputError);
  CHECK_THROWS_AS(BlockAbstraction(g, params(2, Diagonal::Always, 101)), mmp::InputError);
  // A block far larger than the map is one block.
  CHECK(BlockAbstraction(g, params(std::int64_t{1} << 40)).node_count() == 1);
}

TEST_CASE("block abstraction cache: one build per parameters, a copy starts empty, a write rebuilds") {
  Grid g = grid_of({"....", "....", "....", "...."});
  const auto a = mmp::block_abstraction_of(g, params(2));
  CHECK(mmp::block_abstraction_of(g, params(2)) == a);
  CHECK(mmp::block_abstraction_of(g, params(2, Diagonal::Never)) != a);
  CHECK(g.abstractions().size() == 2);
  const Grid copy = g;
  CHECK(copy.abstractions().size() == 0);
  g.padded_mutable()[g.index(0, 0)] = mmp::kBlocked;  // written in place, as the binding's view does
  CHECK_FALSE(a->matches(g));
  const auto b = mmp::block_abstraction_of(g, params(2));
  CHECK(b != a);
  CHECK(b->labels()->at(0, 0) == -1);
  CHECK(a->labels()->at(0, 0) == 0);  // the old one stays whole for its holders
  const Grid moved = std::move(g);
  CHECK(moved.abstractions().size() == 2);
  CHECK(mmp::block_abstraction_of(moved, params(2)) == b);
  // release: only the one held, once; its holders keep it whole.
  CHECK_FALSE(moved.abstractions().release(*a));
  CHECK(moved.abstractions().release(*b));
  CHECK_FALSE(moved.abstractions().release(*b));
  CHECK(moved.abstractions().size() == 1);
  CHECK(b->labels()->at(0, 0) == -1);
  CHECK(mmp::block_abstraction_of(moved, params(2)) != b);
}

TEST_CASE("block abstraction cache: threads sharing a grid get one build") {
  Grid g(300, 300);
  for (std::int32_t i = 0; i < 300; i += 7) g.set_blocked(i, (i * 13) % 300);
  std::vector<std::shared_ptr<const BlockAbstraction>> got(8);
  std::vector<std::thread> threads;
  for (std::size_t t = 0; t < got.size(); ++t) {
    threads.emplace_back([&, t] { got[t] = mmp::block_abstraction_of(g, params(6)); });
  }
  for (auto& t : threads) t.join();
  for (const auto& p : got) CHECK(p == got[0]);
  CHECK(g.abstractions().size() == 1);
}

TEST_CASE("block abstraction cache: a counted write rebuilds, an open view makes every get read the cells") {
  Grid g = grid_of({"....", "....", "....", "...."});
  const auto a = mmp::block_abstraction_of(g, params(2));
  g.set_blocked(1, 1);  // counted: the next get checks the cells and rebuilds
  const auto b = mmp::block_abstraction_of(g, params(2));
  CHECK(b != a);
  CHECK(b->labels()->at(1, 1) == -1);
  g.set_blocked(1, 1);  // written, but to the same value: checked, kept
  CHECK(mmp::block_abstraction_of(g, params(2)) == b);
  g.open_view();
  // The view's own pointer, handed out when it opened: a write through it is
  // not counted while the view is open.
  const_cast<std::uint8_t*>(g.padded())[g.index(2, 2)] = mmp::kBlocked;
  const auto c = mmp::block_abstraction_of(g, params(2));
  CHECK(c != b);
  CHECK(c->labels()->at(2, 2) == -1);
  g.close_view();
  CHECK(mmp::block_abstraction_of(g, params(2)) == c);
}

namespace {

// Travel costs of `g`'s shape: +inf where `walls` has '#', 1 elsewhere.
std::shared_ptr<const mmp::CellCosts> costs_of(const Grid& g, const std::vector<std::string>& walls) {
  std::vector<float> values;
  for (const std::string& row : walls)
    for (const char c : row) values.push_back(c == '#' ? mmp::CellCosts::kInf : 1.0f);
  return mmp::CellCosts::for_grid(g, values.data(), g.width());
}

}  // namespace

TEST_CASE("block abstraction with costs: the cells they block are walls, as in a grid that blocks them") {
  const std::vector<std::string> map = {"........", "..#.....", "........", "....#...", "........", "........"};
  const std::vector<std::string> zone = {"........", ".###....", ".#.#....", ".####...", "....#...", "........"};
  const Grid g = grid_of(map);
  const auto costs = costs_of(g, zone);
  std::vector<std::string> both = map;
  for (std::size_t y = 0; y < map.size(); ++y)
    for (std::size_t x = 0; x < map[y].size(); ++x)
      if (zone[y][x] == '#') both[y][x] = '#';
  const Grid walls = grid_of(both);
  for (const Diagonal d : {Diagonal::Always, Diagonal::NoCornerCut, Diagonal::Never}) {
    for (const std::int64_t block : {1, 2, 3, 8}) {
      const BlockAbstraction a(g, params(block, d, 2), costs.get());
      const BlockAbstraction b(walls, params(block, d, 2));
      CHECK(a.node_count() == b.node_count());
      CHECK(a.cells_labelled() == b.cells_labelled());
      CHECK(a.edge_lo() == b.edge_lo());
      CHECK(a.edge_hi() == b.edge_hi());
      CHECK(a.portals() == b.portals());
      CHECK(a.reps() == b.reps());
      CHECK(a.gap() == b.gap());
      for (std::int32_t y = 0; y < a.height(); ++y) CHECK(row_labels(a, y) == row_labels(b, y));
      CHECK(a.matches(g, costs.get()));
      CHECK_FALSE(a.matches(g));  // the zone's cells are free in the grid
    }
  }
  // The cell at (2, 2) is free but walled in by the zone: a node of its own.
  CHECK(BlockAbstraction(g, params(8), costs.get()).labels()->at(2, 2) >= 0);
  const Grid small(3, 3);
  CHECK_THROWS_AS(BlockAbstraction(g, params(2), costs_of(small, {"...", "...", "..."}).get()), mmp::InputError);
}

TEST_CASE("block abstraction cache: costs are part of the key, and the slot keeps them alive") {
  Grid g = grid_of({"....", "....", "....", "...."});
  const auto plain = mmp::block_abstraction_of(g, params(2));
  std::weak_ptr<const mmp::CellCosts> gone;
  std::shared_ptr<const BlockAbstraction> costed;
  {
    const auto costs = costs_of(g, {".#..", ".#..", ".#..", ".#.."});
    gone = costs;
    costed = mmp::block_abstraction_of(g, params(2), costs);
    CHECK(costed != plain);
    CHECK(mmp::block_abstraction_of(g, params(2), costs) == costed);
    CHECK(g.abstractions().holds(params(2), costs.get()));
    CHECK(costed->labels()->at(1, 0) == -1);
    CHECK(plain->labels()->at(1, 0) >= 0);
  }
  CHECK_FALSE(gone.expired());  // held by its slot: its address names no other costs
  CHECK(g.abstractions().size() == 2);
  CHECK(mmp::block_abstraction_of(g, params(2)) == plain);
  CHECK(g.abstractions().release(*costed));
  CHECK(gone.expired());  // let go with the abstraction
  CHECK(g.abstractions().size() == 1);
}
