// Compatibility mode llm-astar (compat.hpp): the three rules on hand-built
// maps (the traces are in tests/core/test_compat.py, which checks the same counts
// through Python).
#include <doctest/doctest.h>

#include "mmp/compat.hpp"
#include "mmp/errors.hpp"
#include "mmp/io.hpp"
#include "mmp/search.hpp"

using mmp::Cell;
using mmp::Compat;

TEST_CASE("compat rule 1: a zero-length barrier blocks nothing, others as before") {
  const std::string text =
      R"({"range_x": [0, 5], "range_y": [0, 3], "horizontal_barriers": [[1, 2, 2]],
          "vertical_barriers": [], "start": [1, 1], "goal": [3, 1]})";
  const mmp::Scene off = mmp::parse_query_json(text, "q.json");
  const mmp::Scene on = mmp::parse_query_json(text, "q.json", Compat::LlmAstar);
  CHECK(off.grid.blocked(2, 1));
  CHECK_FALSE(on.grid.blocked(2, 1));
  CHECK(on.compat == Compat::LlmAstar);
  CHECK(on.horizontal.size() == 1);  // the list stays as the file gives it
  const mmp::SearchResult r = mmp::search(on.grid, Cell(1, 1), Cell(3, 1));
  CHECK(r.found);
  CHECK(r.operations == 3);
  CHECK(r.storage == 12);
  CHECK_FALSE(mmp::search(off.grid, Cell(1, 1), Cell(3, 1)).found);
}

TEST_CASE("compat rule 2: the published waypoint filter") {
  const mmp::Scene s = mmp::parse_query_json(
      R"({"range_x": [0, 12], "range_y": [0, 10], "horizontal_barriers": [[5, 3, 6]],
          "vertical_barriers": [[9, 2, 2]]})",
      "q.json", Compat::LlmAstar);
  const Cell start(3, 3), goal(8, 7);
  const auto f = mmp::llm_astar_waypoints(s.grid, s.horizontal, s.vertical, start, goal,
                                          {start, Cell(5, 5), Cell(6, 5), Cell(9, 2), Cell(2, 2), Cell(1, 4), goal});
  // (5, 5) is in range(3, 6) of its row; the end cell (6, 5) and the point
  // barrier's cell (9, 2) are not; (1, 4) is outside 1 < x < W-2.
  CHECK(f.waypoints == std::vector<Cell>{Cell(6, 5), Cell(9, 2), Cell(2, 2)});
  CHECK(f.dropped == std::vector<Cell>{Cell(5, 5), Cell(1, 4)});
}

TEST_CASE("compat rules 2 and 3 in the search: waypoints as given, the goal as target when none") {
  const mmp::Scene s = mmp::parse_query_json(
      R"({"range_x": [0, 6], "range_y": [0, 6], "horizontal_barriers": [], "vertical_barriers": [[2, 2, 3]]})",
      "q.json", Compat::LlmAstar);
  mmp::SearchOptions compat;
  compat.compat = Compat::LlmAstar;
  // The end cell (2, 3) is blocked but stays a target: switched on generation.
  const mmp::SearchResult end_cell = mmp::search(s.grid, Cell(4, 2), Cell(3, 1), {Cell(2, 3)}, compat);
  CHECK(end_cell.waypoints.size() == 3);
  CHECK(end_cell.target_switches == 1);
  CHECK(end_cell.operations == 3);
  CHECK(end_cell.storage == 12);
  const mmp::SearchResult dropped = mmp::search(s.grid, Cell(4, 2), Cell(3, 1), {Cell(2, 3)});
  CHECK(dropped.dropped_waypoints.size() == 1);
  CHECK(dropped.operations == 2);
  CHECK(dropped.storage == 9);

  const mmp::Scene corner = mmp::parse_query_json(
      R"({"range_x": [0, 7], "range_y": [0, 4], "horizontal_barriers": [], "vertical_barriers": [[4, 1, 2]]})",
      "q.json", Compat::LlmAstar);
  const mmp::SearchResult two_h = mmp::search(corner.grid, Cell(3, 1), Cell(1, 2), {}, compat);
  CHECK(two_h.storage == 14);
  CHECK(mmp::search(corner.grid, Cell(3, 1), Cell(1, 2)).storage == 12);
}

TEST_CASE("compat mode names") {
  CHECK(mmp::parse_compat("off") == Compat::Off);
  CHECK(mmp::parse_compat("llm-astar") == Compat::LlmAstar);
  CHECK(std::string(mmp::to_string(Compat::LlmAstar)) == "llm-astar");
  CHECK_THROWS_AS(mmp::parse_compat("LLM-A*"), mmp::InputError);
}
