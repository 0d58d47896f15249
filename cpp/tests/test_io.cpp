#include <doctest/doctest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "mmp/errors.hpp"
#include "mmp/io.hpp"
#include "mmp/search.hpp"

using mmp::Cell;

namespace {
bool file_exists(const std::string& p) { return std::ifstream(p).good(); }
}  // namespace

TEST_CASE("query file: border and inclusive barriers") {
  const auto s = mmp::parse_query_json(
      R"({"range_x": [0, 10], "range_y": [0, 8], "horizontal_barriers": [[3, 2, 5]],
          "vertical_barriers": [[7, 1, 4]], "start": [1, 1], "goal": [8, 6]})",
      "q.json");
  CHECK(s.grid.width() == 10);
  CHECK(s.grid.height() == 8);
  CHECK(s.grid.blocked(0, 4));
  CHECK(s.grid.blocked(9, 4));
  CHECK(s.grid.blocked(5, 0));
  CHECK(s.grid.blocked(5, 7));
  CHECK(s.grid.blocked(2, 3));
  CHECK(s.grid.blocked(5, 3));
  CHECK_FALSE(s.grid.blocked(6, 3));
  CHECK(s.grid.blocked(7, 4));
  CHECK_FALSE(s.grid.blocked(7, 5));
  REQUIRE(s.queries.size() == 1);
  CHECK(s.queries[0].goal == Cell(8, 6));
  CHECK(s.format == "query");
}

TEST_CASE("scene file: irregular obstacles are rasterised and keep skeletons") {
  const auto s = mmp::parse_query_json(
      R"({"range_x": [0, 20], "range_y": [0, 12], "horizontal_barriers": [], "vertical_barriers": [],
          "irregular_obstacles": [{"type": "circle", "center": [10, 6], "radius": 2.2},
                                  {"type": "polygon", "vertices": [[3, 3], [6, 3], [4.5, 6]]}],
          "start": [1, 1], "goal": [18, 10]})",
      "scene.json");
  CHECK(s.format == "scene");
  REQUIRE(s.irregular.size() == 2);
  CHECK(s.grid.blocked(10, 6));
  CHECK(s.grid.blocked(12, 6));
  CHECK_FALSE(s.grid.blocked(13, 6));
  CHECK(s.irregular[0].skeleton_horizontal.line == 6);
  CHECK(s.irregular[0].skeleton_horizontal.from == 8);
  CHECK(s.irregular[0].skeleton_horizontal.to == 12);
}

TEST_CASE("JSON loaders reject malformed input with a message naming the problem") {
  const auto message = [](const std::string& text) {
    try {
      mmp::parse_json_maps(text, "bad.json");
    } catch (const mmp::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK(message(R"({"range_x": [0, 10], "range_y": [0, 8)").find("invalid JSON") != std::string::npos);
  CHECK(message(R"({"range_x": [0, 10]})").find("range_y") != std::string::npos);
  CHECK(message(R"({"range_x": [0, -10], "range_y": [0, 8]})").find("too small") != std::string::npos);
  CHECK(message(R"({"range_x": [0, "10"], "range_y": [0, 8]})").find("integer") != std::string::npos);
  CHECK(message(R"({"range_x": [0, 10], "range_y": [0, 8], "horizontal_barriers": [[1, 2]]})")
            .find("horizontal_barriers[0]") != std::string::npos);
  CHECK(message(R"({"range_x": [0, 10], "range_y": [0, 8], "start": [1, 1]})").find("together") != std::string::npos);
  CHECK(message(R"({"range_x": [0, 10], "range_y": [0, 8], "start": [1.5, 1], "goal": [2, 2]})").find("integer") !=
        std::string::npos);
  CHECK(message(R"({"range_x": [0, 10], "range_y": [0, 8], "irregular_obstacles": [{"type": "star"}]})").find("star") !=
        std::string::npos);
  CHECK(message(R"({"range_x": [0, 99999999], "range_y": [0, 8]})").find("limit") != std::string::npos);
  CHECK(message(R"([1, 2])").find("map 0") != std::string::npos);
  CHECK(message("").find("invalid JSON") != std::string::npos);
}

TEST_CASE("MovingAI map: terrain characters and malformed files") {
  const auto m = mmp::parse_movingai_map("type octile\nheight 2\nwidth 3\nmap\n.@T\nG.S\n", "t.map");
  CHECK(m.grid.width() == 3);
  CHECK(m.grid.height() == 2);
  CHECK_FALSE(m.grid.blocked(0, 0));
  CHECK(m.grid.blocked(1, 0));
  CHECK(m.grid.blocked(2, 0));
  CHECK_FALSE(m.grid.blocked(0, 1));
  CHECK(m.grid.blocked(2, 1));
  CHECK_THROWS_AS(mmp::parse_movingai_map("type octile\nheight 2\nwidth 3\nmap\n...\n..\n", "t.map"), mmp::InputError);
  CHECK_THROWS_AS(mmp::parse_movingai_map("type octile\nheight 3\nwidth 3\nmap\n...\n...\n", "t.map"), mmp::InputError);
  CHECK_THROWS_AS(mmp::parse_movingai_map("type octile\nheight -2\nwidth 3\nmap\n", "t.map"), mmp::InputError);
  CHECK_THROWS_AS(mmp::parse_movingai_map("type octile\nheight 1\nwidth 3\nmap\n.x.\n", "t.map"), mmp::InputError);
  CHECK_THROWS_AS(mmp::parse_movingai_map("garbage", "t.map"), mmp::InputError);
}

TEST_CASE("MovingAI scenario: optimal lengths reproduced with no-corner-cut") {
  // 5 x 4 map with a wall segment; the optimal octile lengths below are
  // derived by hand: (0,0)->(4,0) is blocked straight, so it goes around the
  // wall cell (2,0): 2 diagonals + 2 straights = 2 + 2 sqrt 2.
  const std::string map = "type octile\nheight 4\nwidth 5\nmap\n..@..\n.....\n.....\n.....\n";
  const auto m = mmp::parse_movingai_map(map, "s.map");
  const auto scen = mmp::parse_movingai_scen(
      "version 1\n0\ts.map\t5\t4\t0\t0\t4\t0\t4.82842712\n0\ts.map\t5\t4\t0\t3\t4\t3\t4\n"
      "0\ts.map\t5\t4\t0\t0\t4\t3\t5.24264069\n",
      "s.scen");
  REQUIRE(scen.queries.size() == 3);
  mmp::SearchOptions opt;
  opt.diagonal = mmp::Diagonal::NoCornerCut;
  opt.heuristic = mmp::Heuristic::Octile;
  for (const auto& q : scen.queries) {
    auto r = mmp::search(m.grid, q.start, q.goal, {}, opt);
    CHECK(r.found);
    CHECK(std::abs(r.length - q.optimal_length) < 1e-6);
  }
  CHECK_THROWS_AS(mmp::parse_movingai_scen("version 1\n0\ts.map\t5\t4\t0\t0\n", "s.scen"), mmp::InputError);
  CHECK_THROWS_AS(mmp::parse_movingai_scen("hello\n", "s.scen"), mmp::InputError);
}

TEST_CASE("points on the command line") {
  CHECK(mmp::parse_point("3,4", "--start") == Cell(3, 4));
  CHECK(mmp::parse_point(" 3 , 4 ", "--start") == Cell(3, 4));
  CHECK_THROWS_AS(mmp::parse_point("3;4", "--start"), mmp::InputError);
  CHECK_THROWS_AS(mmp::parse_point("3,x", "--start"), mmp::InputError);
  CHECK_THROWS_AS(mmp::parse_point("3.5,4", "--start"), mmp::InputError);
  const auto pts = mmp::parse_points("1,2;3,4;", "--waypoints");
  REQUIRE(pts.size() == 2);
  CHECK(pts[1] == Cell(3, 4));
  CHECK(mmp::parse_points("", "--waypoints").empty());
}

TEST_CASE("LLM-A* dataset: all 1000 queries solved with collision-free paths") {
  // Shipped with the repo (datasets/llm_astar): a missing file is a failure, not a skip.
  const std::string path = std::string(MMP_DATASET_DIR) + "/llm_astar/environment_50_30.json";
  REQUIRE(file_exists(path));
  const auto scenes = mmp::load_maps(path);
  REQUIRE(scenes.size() == 100);
  int solved = 0, queries = 0;
  for (const auto& s : scenes) {
    CHECK(s.grid.width() == 51);
    CHECK(s.grid.height() == 31);
    mmp::Searcher searcher(s.grid);
    for (const auto& q : s.queries) {
      ++queries;
      auto r = searcher.search(q.start, q.goal, {});
      if (!r.found) continue;
      ++solved;
      for (const Cell& c : r.path) CHECK_FALSE(s.grid.blocked(c));
      for (std::size_t i = 1; i < r.path.size(); ++i) {
        CHECK((r.path[i] - r.path[i - 1]).cwiseAbs().maxCoeff() == 1);
      }
    }
  }
  CHECK(queries == 1000);
  CHECK(solved == 1000);
}

TEST_CASE("locate_query: --query-index counts across maps unless --map-index picks one") {
  const std::vector<std::size_t> counts = {3, 0, 2};  // queries per map
  auto at = [&](std::int64_t m, std::int64_t q) {
    const mmp::QueryLocation l = mmp::locate_query(counts, m, q, "f.json");
    return std::pair<std::size_t, std::size_t>(l.scene, l.query);
  };
  using P = std::pair<std::size_t, std::size_t>;
  CHECK(at(-1, -1) == P(0, 0));
  CHECK(at(-1, 2) == P(0, 2));
  CHECK(at(-1, 3) == P(2, 0));  // map 1 has none, so the 4th query is map 2's first
  CHECK(at(-1, 4) == P(2, 1));
  CHECK(at(2, 1) == P(2, 1));
  CHECK(at(1, -1) == P(1, 0));  // a map with no query: the caller needs --start/--goal
  CHECK_THROWS_WITH_AS(at(-1, 5), "--query-index 5 is out of range: f.json holds 5 queries", mmp::InputError);
  CHECK_THROWS_WITH_AS(at(3, -1), "--map-index 3 is out of range: f.json holds 3 maps", mmp::InputError);
  CHECK_THROWS_WITH_AS(at(1, 0), "--query-index 0 is out of range: map 1 of f.json has 0 queries", mmp::InputError);
  CHECK_THROWS_AS(mmp::locate_query({}, -1, -1, "f.json"), mmp::InputError);
}

TEST_CASE("read_file reads regular files only: a folder or a FIFO is refused before reading") {
  char templ[] = "/tmp/mmp-read-file-XXXXXX";
  const char* made = mkdtemp(templ);
  REQUIRE(made != nullptr);
  const std::string dir = made;
  const auto message = [](const std::string& path) {
    try {
      mmp::read_file(path);
    } catch (const mmp::InputError& e) {
      return std::string(e.what());
    }
    return std::string("(read)");
  };
  CHECK(message(dir) == dir + ": is a directory, not a map file");
  const std::string fifo = dir + "/pipe.yaml";
  REQUIRE(mkfifo(fifo.c_str(), 0600) == 0);
  CHECK(message(fifo) == fifo + ": not a regular file");  // opening it would block forever
  CHECK(message(dir + "/none") == dir + "/none: cannot read file (No such file or directory)");
  std::remove(fifo.c_str());
  rmdir(dir.c_str());
}
