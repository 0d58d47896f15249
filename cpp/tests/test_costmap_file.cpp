#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <string>

#include "mmp/costmap_file.hpp"
#include "mmp/errors.hpp"
#include "mmp/npy_costs.hpp"

// A saved costmap's values as travel costs (docs/design.md section 14.3);
// expected figures worked out by hand from Nav2's meanings and Smac 2D's scaling.

namespace {
constexpr float kInf = std::numeric_limits<float>::infinity();

std::string write_temp(const std::string& name, const std::string& bytes) {
  const std::string path = std::string(P_tmpdir) + "/mmp_costmap_test_" + name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}
}  // namespace

TEST_CASE("costmap values: Nav2's meanings, Smac 2D's scaling") {
  using mmp::UnknownRule;
  CHECK(mmp::costmap_travel_cost(0, 2.0, UnknownRule::Blocked) == 1.0f);
  CHECK(mmp::costmap_travel_cost(126, 2.0, UnknownRule::Blocked) == 2.0f);  // 1 + 2 * 126 / 252
  CHECK(mmp::costmap_travel_cost(252, 0.5, UnknownRule::Blocked) == 1.5f);
  CHECK(mmp::costmap_travel_cost(253, 2.0, UnknownRule::Free) == kInf);  // inscribed
  CHECK(mmp::costmap_travel_cost(254, 2.0, UnknownRule::Free) == kInf);  // lethal
  CHECK(mmp::costmap_travel_cost(255, 2.0, UnknownRule::Blocked) == kInf);
  CHECK(mmp::costmap_travel_cost(255, 2.0, UnknownRule::Free) == 1.0f);
  CHECK_THROWS_AS(mmp::costmap_travel_cost(256, 2.0, UnknownRule::Free), mmp::InputError);
  CHECK_THROWS_AS(mmp::costmap_travel_cost(1, -1.0, UnknownRule::Free), mmp::InputError);
  CHECK_THROWS_AS(mmp::costmap_travel_cost(1, std::nan(""), UnknownRule::Free), mmp::InputError);
  CHECK_THROWS_AS(mmp::costmap_travel_cost(1, 2e6, UnknownRule::Free), mmp::InputError);
  CHECK(std::string(mmp::costmap_value_meaning(253)) == "inscribed");
  CHECK(std::string(mmp::costmap_value_meaning(7)) == "inflated");
}

TEST_CASE("costmap PGM: P5 and P2 give the same values, row 0 the top row") {
  const std::string p5 =
      write_temp("p5.pgm", std::string("P5\n3 2\n255\n") + std::string("\x00\x7e\xfc\xfd\xfe\xff", 6));
  const std::string p2 = write_temp("p2.pgm", "P2\n# c\n3 2\n255\n0 126 252\n253 254 255\n");
  for (const std::string& path : {p5, p2}) {
    const mmp::CostmapValues c = mmp::read_costmap_pgm(path);
    CHECK(c.width == 3);
    CHECK(c.height == 2);
    CHECK(c.values == std::vector<std::uint8_t>{0, 126, 252, 253, 254, 255});
    CHECK_NOTHROW(mmp::check_costmap_size(c, 3, 2, path));
    CHECK_THROWS_WITH(mmp::check_costmap_size(c, 2, 3, path),
                      (path + ": the costmap is 3 x 2 cells, the map is 2 x 3").c_str());
    const std::vector<float> t = mmp::costmap_travel_costs(c, 2.0, mmp::UnknownRule::Blocked);
    CHECK(t == std::vector<float>{1.0f, 2.0f, 3.0f, kInf, kInf, kInf});
    std::remove(path.c_str());
  }
}

TEST_CASE("costmap PGM: another depth or no PGM is one line naming the file") {
  const std::string deep = write_temp("deep.pgm", "P2\n1 1\n65535\n7\n");
  CHECK_THROWS_WITH(
      mmp::read_costmap_pgm(deep),
      (deep + ": a costmap is an 8-bit image (PGM maxval 255, values 0..255), this one has maxval 65535").c_str());
  const std::string low = write_temp("low.pgm", "P2\n1 1\n100\n7\n");
  CHECK_THROWS_AS(mmp::read_costmap_pgm(low), mmp::InputError);
  const std::string ppm = write_temp("c.ppm", "P6\n1 1\n255\nabc");
  CHECK_THROWS_AS(mmp::read_costmap_pgm(ppm), mmp::InputError);
  CHECK_THROWS_AS(mmp::read_costmap_pgm(std::string(P_tmpdir) + "/mmp_costmap_test_none.pgm"), mmp::InputError);
  for (const std::string& p : {deep, low, ppm}) std::remove(p.c_str());
}

TEST_CASE("npy costs: np.save's float64 and float32 files, and what is refused") {
  const auto npy = [](const std::string& descr, const std::string& shape, const std::string& body) {
    const std::string header = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': " + shape + ", }\n";
    const char len[2] = {static_cast<char>(header.size() & 0xff), static_cast<char>(header.size() >> 8)};
    return std::string("\x93NUMPY\x01\x00", 8) + std::string(len, 2) + header + body;
  };
  std::string f8, f4;
  for (double v : {1.0, 2.5, std::numeric_limits<double>::infinity()}) f8.append(reinterpret_cast<char*>(&v), 8);
  for (float v : {1.0f, 2.5f, kInf}) f4.append(reinterpret_cast<char*>(&v), 4);
  const std::string a = write_temp("a.npy", npy("<f8", "(1, 3)", f8));
  const std::string b = write_temp("b.npy", npy("<f4", "(1, 3)", f4));
  for (const std::string& p : {a, b}) CHECK(mmp::read_npy_costs(p, 3, 1) == std::vector<float>{1.0f, 2.5f, kInf});
  CHECK_THROWS_WITH(mmp::read_npy_costs(a, 1, 3), (a + ": the costs are 3 x 1 cells, the map is 1 x 3").c_str());
  double low = 0.5;
  const std::string c = write_temp("c.npy", npy("<f8", "(1, 1)", std::string(reinterpret_cast<char*>(&low), 8)));
  CHECK_THROWS_WITH(mmp::read_npy_costs(c, 1, 1),
                    (c + ": cell (0, 0) costs 0.5: a cost is a number >= 1 (inf blocks a cell)").c_str());
  const std::string d = write_temp("d.npy", npy("<i8", "(1, 3)", f8));
  CHECK_THROWS_AS(mmp::read_npy_costs(d, 3, 1), mmp::InputError);
  const std::string e = write_temp("e.npy", npy("<f8", "(1, 3)", f8.substr(0, 16)));
  CHECK_THROWS_WITH(mmp::read_npy_costs(e, 3, 1), (e + ": the .npy data ends early").c_str());
  for (const std::string& p : {a, b, c, d, e}) std::remove(p.c_str());
}
