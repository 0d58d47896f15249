// Explicit limits (mmp/limits.hpp) and the regressions the fuzzers found:
// every limit is enforced where input enters, with a clear InputError, and
// size arithmetic cannot overflow.
#include <doctest/doctest.h>

#include <unistd.h>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "mmp/errors.hpp"
#include "mmp/io.hpp"
#include "mmp/limits.hpp"
#include "mmp/obstacles.hpp"
#include "mmp/search.hpp"

using mmp::Cell;
namespace L = mmp::limits;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const mmp::InputError& e) {
    return e.what();
  }
  return "";
}
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
}  // namespace

// The padded grid index is 32-bit and the OPEN order key is x * H + y in 32
// bits: both must fit for the largest map the limits admit.
static_assert(L::kMaxCells <= L::kMaxSide * L::kMaxSide);
static_assert(L::kMaxCells + 2 * (L::kMaxSide + L::kMaxCells) + 4 < (std::int64_t{1} << 32),
              "(W + 2) * (H + 2) must fit in uint32");
static_assert(L::kMaxGridBytes == L::kMaxCells * L::kBytesPerCell);
static_assert(L::kMaxCoordinate * L::kMaxCoordinate * 2 < std::numeric_limits<std::int64_t>::max(),
              "dx*dx + dy*dy of coordinates must fit in int64");
static_assert(L::kMaxCoordinate < std::numeric_limits<std::int32_t>::max());

TEST_CASE("limits: grid sides and cell count") {
  CHECK(contains(error_of([] { mmp::Grid(0, 5); }), "must be positive"));
  CHECK(contains(error_of([] { mmp::Grid(-3, 5); }), "must be positive"));
  CHECK(contains(error_of([] { mmp::Grid(L::kMaxSide + 1, 1); }), "exceeds the limit"));
  CHECK(contains(error_of([] { mmp::Grid(1, L::kMaxSide + 1); }), "exceeds the limit"));
  // Both sides allowed, the product not (and W * H would overflow int32).
  CHECK(contains(error_of([] { mmp::Grid(L::kMaxSide, L::kMaxSide); }), "cells"));
  CHECK(contains(error_of([] { mmp::Grid(std::int64_t{1} << 40, std::int64_t{1} << 40); }), "exceeds the limit"));
  const mmp::Grid g(L::kMaxSide, 1);
  CHECK(g.padded_size() == static_cast<std::size_t>(L::kMaxSide + 2) * 3);
}

TEST_CASE("limits: JSON map sizes, coordinates and numbers") {
  const auto q = [](const std::string& body) {
    return error_of([&] { mmp::parse_query_json(body, "q.json"); });
  };
  CHECK(contains(q(R"({"range_x": [0, 65537], "range_y": [0, 5]})"), "exceeds the limit"));
  CHECK(contains(q(R"({"range_x": [0, 65536], "range_y": [0, 65536]})"), "q.json: "));
  CHECK(contains(q(R"({"range_x": [0, 65536], "range_y": [0, 65536]})"), "cells"));
  CHECK(contains(q(R"({"range_x": [0, 1e10], "range_y": [0, 5]})"), "out of range"));
  // Regression: unsigned values above INT64_MAX used to wrap (this one to -1).
  CHECK(contains(q(R"({"range_x": [0, 18446744073709551615], "range_y": [0, 5]})"), "out of range"));
  CHECK(contains(q(R"({"range_x": [0, 10], "range_y": [0, 5], "horizontal_barriers": [[18446744073709551615, 0, 9]]})"),
                 "out of range"));
  CHECK(contains(q(R"({"range_x": [0, 10.5], "range_y": [0, 5]})"), "must be an integer"));
  CHECK(contains(q(R"({"range_x": [0, 10], "range_y": [0, 5], "start": [1, 1], "goal": [2, 3000000000]})"),
                 "out of range"));
  CHECK(contains(q(R"({"range_x": [0, 10], "range_y": [0, 5], "horizontal_barriers": [[1, -1e12, 3]]})"),
                 "out of range"));
  // Huge but in-range barrier ends are clipped to the map, not looped over.
  const auto s = mmp::parse_query_json(
      R"({"range_x": [0, 10], "range_y": [0, 5], "horizontal_barriers": [[2, -1000000000, 1000000000]]})", "q.json");
  CHECK(s.grid.blocked(5, 2));
}

TEST_CASE("regression (fuzz_llm_astar_env): a number too large for a double is an InputError") {
  // nlohmann raises out_of_range.406 for it, which used to escape as a crash.
  const std::string env = "[1111111111111111e1111111111111111111111111111111.[";
  CHECK(contains(error_of([&] { mmp::parse_llm_astar_environments(env, "env.json"); }), "env.json: invalid JSON"));
  CHECK(contains(error_of([&] { mmp::parse_query_json(R"({"range_x": [0, 1e999]})", "q.json"); }), "invalid JSON"));
  CHECK(contains(error_of([&] { mmp::parse_json_maps("[1e400]", "m.json"); }), "invalid JSON"));
}

TEST_CASE("limits: waypoints") {
  const mmp::Grid g(8, 8);
  std::vector<Cell> many(static_cast<std::size_t>(L::kMaxWaypoints) + 1, Cell(3, 3));
  CHECK(contains(error_of([&] { mmp::search(g, Cell(1, 1), Cell(6, 6), many); }), "waypoints"));
  many.pop_back();
  CHECK(mmp::search(g, Cell(1, 1), Cell(6, 6), many).found);
}

TEST_CASE("limits: alpha and weight outside their ranges") {
  const mmp::Grid g(5, 5);
  for (double a : std::vector<double>{0.0, -0.5, 1.0000001, 2.0, std::nan(""), INFINITY, -INFINITY}) {
    mmp::SearchOptions o;
    o.alpha = a;
    CHECK(contains(error_of([&] { mmp::search(g, Cell(0, 0), Cell(4, 4), {Cell(2, 2)}, o); }), "alpha"));
  }
  for (double w : std::vector<double>{0.99, std::nan(""), INFINITY, -1.0}) {
    mmp::SearchOptions o;
    o.weight = w;
    CHECK(contains(error_of([&] { mmp::search(g, Cell(0, 0), Cell(4, 4), {}, o); }), "weight"));
  }
}

TEST_CASE("limits: endpoints and waypoints far outside the map") {
  const mmp::Grid g(5, 5);
  const std::int32_t big = std::numeric_limits<std::int32_t>::max();
  CHECK(contains(error_of([&] { mmp::search(g, Cell(big, 0), Cell(4, 4)); }), "outside"));
  CHECK(contains(error_of([&] { mmp::search(g, Cell(0, 0), Cell(-big, -big)); }), "outside"));
  CHECK(contains(error_of([&] { mmp::search(g, Cell(0, 0), Cell(4, 4), {Cell(big, big)}); }), "waypoint 1"));
  CHECK_FALSE(mmp::segment_free(g, Cell(0, 0), Cell(big, big)));
  CHECK_FALSE(mmp::segment_free(g, Cell(-big, -big), Cell(big, big)));
}

TEST_CASE("limits: polygon vertices, circle radius, shape coordinates") {
  std::vector<Eigen::Vector2d> verts(static_cast<std::size_t>(L::kMaxPolygonVertices) + 1, Eigen::Vector2d(1, 1));
  CHECK(contains(error_of([&] { mmp::make_polygon(verts, 10, 10); }), "more than"));
  CHECK(contains(error_of([] { mmp::make_polygon({{0, 0}, {1e300, 0}, {0, 5}}, 10, 10); }), "within"));
  CHECK(contains(error_of([] { mmp::make_polygon({{0, 0}, {std::nan(""), 0}, {0, 5}}, 10, 10); }), "finite"));
  CHECK(contains(error_of([] { mmp::make_circle({5, 5}, 0.0, 10, 10); }), "radius"));
  CHECK(contains(error_of([] { mmp::make_circle({5, 5}, 1e7, 10, 10); }), "radius"));
  CHECK(contains(error_of([] { mmp::make_circle({5, 5}, std::nan(""), 10, 10); }), "radius"));
  CHECK(contains(error_of([] { mmp::make_circle({INFINITY, 5}, 1, 10, 10); }), "centre"));
  CHECK(contains(error_of([] { mmp::make_circle({-1e9, 5}, 1, 10, 10); }), "outside the map"));
  // A huge circle over a small map only rasterises the map's cells.
  CHECK(mmp::make_circle({5, 5}, 1e6, 10, 10).cells.size() == 100);
}

TEST_CASE("limits: irregular obstacle count and their cells in all") {
  std::string body = R"({"range_x": [0, 10], "range_y": [0, 10], "irregular_obstacles": [)";
  for (std::int64_t i = 0; i <= L::kMaxObstacles; ++i) body += (i ? "," : "") + std::string("1");
  body += "]}";
  CHECK(contains(error_of([&] { mmp::parse_query_json(body, "s.json"); }), "too many irregular obstacles"));

  // Map-sized circles: each alone is fine, together they exceed kMaxObstacleCells.
  const std::int64_t side = 2048;
  const std::int64_t per = side * side;
  const std::int64_t n = L::kMaxObstacleCells / per + 1;
  std::string many = R"({"range_x": [0, 2048], "range_y": [0, 2048], "irregular_obstacles": [)";
  for (std::int64_t i = 0; i < n; ++i)
    many += (i ? "," : "") + std::string(R"({"type": "circle", "center": [1024, 1024], "radius": 5000})");
  many += "]}";
  CHECK(contains(error_of([&] { mmp::parse_query_json(many, "s.json"); }), "cells in all"));
}

TEST_CASE("limits and regressions: MovingAI sizes and coordinates") {
  const auto scen = [](const std::string& body) {
    return error_of([&] { mmp::parse_movingai_scen(body, "a.scen"); });
  };
  // 4294967297 is 10 digits: it used to wrap to 1 when narrowed to int32.
  CHECK(contains(scen("version 1\n0 a.map 10 10 4294967297 1 2 2 1.0\n"), "out of range"));
  CHECK(contains(scen("version 1\n0 a.map 10 10 1 1 2 -9999999999 1.0\n"), "is not an integer"));
  CHECK(contains(scen("version 1\n0 a.map 0 10 1 1 2 2 1.0\n"), "map size"));
  CHECK(contains(scen("version 1\n0 a.map 10 99999 1 1 2 2 1.0\n"), "map size"));
  CHECK(contains(scen("version 1\n0 a.map 10 10 1 1 2 2 nan\n"), "optimal length"));
  CHECK(contains(scen("version 1\n0 a.map 10 10 1 1 2 2 1e999\n"), "optimal length"));
  const auto f = mmp::parse_movingai_scen("version 1\n0 a.map 10 10 1 2 3 4 5.5\n", "a.scen");
  REQUIRE(f.queries.size() == 1);
  CHECK(f.queries[0].start == Cell(1, 2));

  const auto map = [](const std::string& body) {
    return error_of([&] { mmp::parse_movingai_map(body, "a.map"); });
  };
  CHECK(contains(map("type octile\nheight 9999999999\nwidth 3\nmap\n"), "a.map: "));
  CHECK(contains(map("type octile\nheight 60000\nwidth 60000\nmap\n"), "a.map: "));
  CHECK(contains(map("type octile\nheight 60000\nwidth 60000\nmap\n"), "exceeds the limit"));
  CHECK(contains(map("type octile\nheight -1\nwidth 3\nmap\n"), "positive"));

  CHECK(contains(error_of([] { mmp::parse_points("99999999999,1", "--waypoints"); }), "--waypoints"));
  CHECK(contains(error_of([] { mmp::parse_points("2000000000,1", "--waypoints"); }), "--waypoints"));
}

TEST_CASE("limits: file size") {
  char path[] = "/tmp/mmp_limits_XXXXXX.json";
  const int fd = mkstemps(path, 5);
  REQUIRE(fd >= 0);
  // A sparse file one byte over the limit: rejected before anything is read.
  REQUIRE(ftruncate(fd, L::kMaxFileBytes + 1) == 0);
  close(fd);
  CHECK(contains(error_of([&] { mmp::read_file(path); }), "limit"));
  CHECK(contains(error_of([&] { mmp::load_maps(path); }), "limit"));
  std::remove(path);
  CHECK(contains(error_of([] { mmp::read_file("/nonexistent/dir/x.json"); }), "cannot read"));
}
