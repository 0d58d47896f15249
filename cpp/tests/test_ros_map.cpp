// The ROS map readers (the map_server YAML through yaml-cpp, PGM, the
// map_server rules, the world frame). Expected values are worked out by hand
// from the rules in ros_map.hpp / pgm.hpp (docs/design.md section 4);
// tests/core/test_ros_yaml_pyyaml.py checks the YAML values against PyYAML.
#include <doctest/doctest.h>

#include <unistd.h>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "mmp/errors.hpp"
#include "mmp/io.hpp"
#include "mmp/limits.hpp"
#include "mmp/map_frame.hpp"
#include "mmp/message_text.hpp"
#include "mmp/pgm.hpp"
#include "mmp/ros_map.hpp"

using mmp::Cell;

namespace {

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const mmp::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::string bytes(std::initializer_list<int> values) {
  std::string out;
  for (int v : values) out.push_back(static_cast<char>(v));
  return out;
}

// A scratch folder for YAML + PGM pairs.
struct TempDir {
  std::string path;
  TempDir() {
    char templ[] = "/tmp/mmp-ros-test-XXXXXX";
    const char* made = mkdtemp(templ);
    REQUIRE(made != nullptr);
    path = made;
  }
  ~TempDir() { std::system(("rm -rf '" + path + "'").c_str()); }
  std::string write(const std::string& name, const std::string& content) const {
    const std::string p = path + "/" + name;
    std::ofstream(p, std::ios::binary) << content;
    return p;
  }
};

// B blocked, . free, per row: the map loaded with unknown blocked and free.
std::string cells(const mmp::Scene& blocked, const mmp::Scene& free) {
  std::string out;
  for (int y = 0; y < blocked.grid.height(); ++y) {
    if (y) out += "|";
    for (int x = 0; x < blocked.grid.width(); ++x) {
      const bool b = blocked.grid.blocked(x, y), f = free.grid.blocked(x, y);
      out += b && f ? 'B' : b ? '?' : '.';
    }
  }
  return out;
}

std::string classify(const TempDir& dir, const std::string& pgm, const std::string& yaml_extra) {
  dir.write("m.pgm", pgm);
  const std::string yaml = dir.write("m.yaml", "image: m.pgm\n" + yaml_extra);
  return cells(mmp::load_ros_map(yaml, mmp::UnknownRule::Blocked), mmp::load_ros_map(yaml, mmp::UnknownRule::Free));
}

std::string p5(int w, int h, std::initializer_list<int> values, int maxval = 255) {
  return "P5\n" + std::to_string(w) + " " + std::to_string(h) + "\n" + std::to_string(maxval) + "\n" + bytes(values);
}

}  // namespace

TEST_CASE("ROS map YAML: real YAML as map_server reads it (yaml-cpp)") {
  const auto read = [](const std::string& yaml) {
    return mmp::parse_ros_map_yaml(yaml, "m.yaml");
  };
  // comments, quotes, a flow list, keys in any order, CRLF, a document start and end
  const mmp::RosMapInfo a = read(
      "%YAML 1.2\n---\n# map\r\nresolution: 0.05  # metres\r\nimage: 'my #map.pgm'\r\n"
      "origin: [ -1, 2.5, -0.0 ]\r\nnegate: \"1\"\r\nfree_thresh: .1\r\nmode: Scale\r\n...\n");
  CHECK(a.image == "my #map.pgm");
  CHECK(a.resolution == 0.05);
  CHECK(a.has_resolution);
  REQUIRE(a.origin);
  CHECK(*a.origin == Eigen::Vector3d(-1, 2.5, 0));
  CHECK(a.negate);
  CHECK(a.free_thresh == 0.1);
  CHECK(a.occupied_thresh == 0.65);  // the default
  CHECK(a.mode == mmp::RosMode::Scale);
  // a block list for origin, an alias to it, a BOM, escapes in double quotes
  const mmp::RosMapInfo b =
      read("\xef\xbb\xbfimage: \"caf\\u00e9.pgm\"\nbase: &o\n  - 1e1\n  - +2.\n  - 0\norigin: *o\nnegate: on\n");
  CHECK(b.image == "caf\xc3\xa9.pgm");
  CHECK(*b.origin == Eigen::Vector3d(10, 2, 0));
  CHECK(b.negate);
  CHECK_FALSE(b.has_resolution);
  CHECK(b.resolution == 1.0);
  // '#' inside a word is no comment; other keys, nested or not, are ignored
  CHECK(read("image: a#b.pgm\nextra: {k: [1, {x: y}]}\n? [complex]\n: key\n").image == "a#b.pgm");
  // Nav2's negate: an integer, else a YAML boolean (true/True/TRUE, yes, on, y)
  for (const char* t : {"1", "true", "True", "YES", "on", "y"})
    CHECK_MESSAGE(read(std::string("image: m\nnegate: ") + t).negate, t);
  for (const char* f : {"0", "false", "No", "OFF", "n"})
    CHECK_MESSAGE(!read(std::string("image: m\nnegate: ") + f).negate, f);
  // numbers as yaml-cpp converts them: C-locale decimals, .inf / .nan (then refused), no '_' or hex
  CHECK(read("image: m\nresolution: 5e-2\n").resolution == 0.05);
  CHECK(read("image: m\nresolution: '0.25'\n").resolution == 0.25);
  CHECK(read("image: m\nresolution: !!str 0.5\n").resolution == 0.5);  // tags do not change map_server's reading
}

TEST_CASE("ROS map YAML: refusals in one line naming the file and the key") {
  const auto err = [](const std::string& yaml) {
    return error_of([&] { mmp::parse_ros_map_yaml(yaml, "m.yaml"); });
  };
  CHECK(err("image: \xff.pgm\n") == "m.yaml: not a text file");
  CHECK(err("a: \xed\xa0\x80\n") == "m.yaml: not a text file");  // a surrogate
  CHECK(err("a: \xc0\xaf\n") == "m.yaml: not a text file");      // overlong
  CHECK(err(std::string("image: m.pgm\nx: a\0b\n", 20)) ==
        "m.yaml: line 2 holds the control character U+0000 (YAML text is printable)");
  CHECK(err("image: m\x7f.pgm\n") == "m.yaml: line 1 holds the control character U+007F (YAML text is printable)");
  CHECK(err("image: m.pgm\r\nresolution: 1\rnegate: 0\r\n") ==
        "m.yaml: line 2 ends with a lone CR: map_server's YAML parser (yaml-cpp) reads LF or CR LF line ends");
  CHECK(err("image: m.pgm\r") ==
        "m.yaml: line 1 ends with a lone CR: map_server's YAML parser (yaml-cpp) reads LF or CR LF line ends");
  CHECK(err("image: m.pgm\norigin: [1, 2, 0\n") ==
        "m.yaml: not valid YAML: end of sequence flow not found (line 3, column 1)");
  CHECK(err("image: m.pgm\n\tresolution: 1\n") ==
        "m.yaml: not valid YAML: illegal tab when looking for indentation (line 2, column 1)");
  // yaml-cpp 0.8 names the anchor after its message, 0.7 does not
  CHECK(contains(err("image: m.pgm\norigin: *o\n"), "m.yaml: not valid YAML: the referenced anchor is not defined"));
  CHECK(contains(err("image: m.pgm\norigin: *o\n"), " (line 2, column 9)"));
  CHECK(err("- image\n- m.pgm\n") == "m.yaml: not a map_server YAML: the document is a list, not keys with values");
  CHECK(err("m.pgm\n") == "m.yaml: not a map_server YAML: the document is a single value, not keys with values");
  CHECK(err("image: a.pgm\nimage: b.pgm\n") == "m.yaml: key 'image' is given twice");
  CHECK(err("image: m.pgm\nresolution :0.05\n") ==
        "m.yaml: line 2: 'resolution :0.05' has no ': ' after it (not 'key: value')");
  CHECK(err("image: m.pgm\n---\nimage: n.pgm\n") ==
        "m.yaml: holds more than one YAML document (a map_server YAML is one)");
  // outdented text after the first line's keys is a second document to yaml-cpp
  CHECK(err("  resolution: 1\nimage: m.pgm\n") ==
        "m.yaml: holds more than one YAML document (a map_server YAML is one)");
  CHECK(err("") == "m.yaml: missing key 'image'");
  CHECK(err("# nothing\n") == "m.yaml: missing key 'image'");
  CHECK(err("image:\n") == "m.yaml: image must name a file, got ''");
  CHECK(err("image: ''\n") == "m.yaml: image must name a file, got ''");
  CHECK(err("image: [a, b]\n") == "m.yaml: image must name a file, got '[a, b]'");
  CHECK(err("image: \"a\\0b\"\n") == "m.yaml: image name holds a NUL byte");
  CHECK(err("image: m\nresolution: 1_0\n") == "m.yaml: resolution must be a number");  // Python's float() took it
  CHECK(err("image: m\nresolution: 0x10\n") == "m.yaml: resolution must be a number");
  CHECK(err("image: m\nresolution: inf\n") == "m.yaml: resolution must be a number");  // YAML's is .inf
  CHECK(err("image: m\nresolution: 1e999\n") == "m.yaml: resolution must be a number");
  CHECK(err("image: m\nresolution: .inf\n") == "m.yaml: resolution must be a finite number > 0, got '.inf'");
  CHECK(err("image: m\nresolution: [1]\n") == "m.yaml: resolution must be a number");
  CHECK(err("image: m\nnegate: tRuE\n") == "m.yaml: negate must be 0 or 1 (or true/false), got 'tRuE'");
  CHECK(err("image: m\nnegate: [1]\n") == "m.yaml: negate must be 0 or 1 (or true/false), got '[1]'");
  CHECK(err("image: m\nmode: {a: b}\n") == "m.yaml: mode must be one of trinary, scale, raw, got '{a: b}'");
  CHECK(err("image: m\norigin: 1, 2, 0\n") ==
        "m.yaml: origin must be [x, y, yaw] (three finite numbers), got '1, 2, 0'");
  CHECK(err("image: m\norigin: [1, 2, [0]]\n") ==
        "m.yaml: origin must be [x, y, yaw] (three finite numbers), got '[1, 2, [0]]'");
  CHECK(err("image: m\norigin: [.nan, 2, 0]\n") ==
        "m.yaml: origin must be [x, y, yaw] (three finite numbers), got '[.nan, 2, 0]'");
}

TEST_CASE("ROS map YAML: depth and node caps before yaml-cpp builds the document") {
  const auto err = [](const std::string& yaml) {
    return error_of([&] { mmp::parse_ros_map_yaml(yaml, "m.yaml"); });
  };
  const std::int64_t depth = mmp::limits::kMaxYamlDepth;
  // the top-level mapping is one level: a value nested depth - 1 deep is the most
  const std::string deepest(static_cast<std::size_t>(depth - 1), '[');
  CHECK(mmp::parse_ros_map_yaml("image: m\nx: " + deepest + std::string(deepest.size(), ']') + "\n", "m").image == "m");
  CHECK(err("image: m\nx: " + deepest + "[" + std::string(deepest.size() + 1, ']') + "\n") ==
        "m.yaml: YAML nested deeper than " + std::to_string(depth) + " levels (line 2)");
  // far past yaml-cpp's own guard (2000 levels): refused at the cap, the stack never deep
  CHECK(contains(err("x: " + std::string(100000, '[')), "YAML nested deeper than"));
  std::string dashes;
  for (int i = 0; i < 50000; ++i) dashes += "- ";
  CHECK(contains(err(dashes + "x"), "YAML nested deeper than"));
  std::string block = "image: m\n";
  for (int i = 0; i < 40; ++i) block += std::string(static_cast<std::size_t>(i), ' ') + "k:\n";
  CHECK(contains(err(block), "YAML nested deeper than"));
  // nodes: a list of kMaxYamlNodes scalars is over the cap with the keys around it
  std::string many = "image: m\nx: [";
  for (std::int64_t i = 0; i < mmp::limits::kMaxYamlNodes; ++i) many += "1,";
  CHECK(err(many + "]\n") == "m.yaml: YAML document holds more than " + std::to_string(mmp::limits::kMaxYamlNodes) +
                                 " nodes (a map_server YAML holds about twenty)");
  // an alias bomb is a few nodes: nothing is expanded, and the message shows a bounded text
  std::string bomb = "a: &a [x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i < 12; ++i) {
    bomb += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [";
    for (int k = 0; k < 8; ++k) bomb += std::string(k ? ", " : "") + (i == 1 ? "*a" : "*a" + std::to_string(i - 1));
    bomb += "]\n";
  }
  CHECK(err(bomb + "image: m\nmode: *a11\n").size() < 160);
  // an alias inside its own anchor is a cycle: the message stops at its budget
  CHECK(contains(err("a: &a [*a]\nimage: m\nmode: *a\n"), "got '[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[["));
  CHECK(contains(err("a: &a {k: *a}\nimage: m\norigin: *a\n"), "origin must be [x, y, yaw]"));
  CHECK(contains(err(bomb + "image: m\nmode: *a11\n"),
                 "mode must be one of trinary, scale, raw, got '[[[[[[[[[[[[x, x, x"));
}

TEST_CASE("world points: two finite decimal numbers") {
  using mmp::parse_world_point;
  CHECK(parse_world_point(" 0.05 ,-1.5", "--start") == Eigen::Vector2d(0.05, -1.5));
  CHECK(parse_world_point("1_000.5,1.", "--start") == Eigen::Vector2d(1000.5, 1.0));
  CHECK(parse_world_point(".5e1,-1.e2", "--start") == Eigen::Vector2d(5.0, -100.0));
  CHECK(parse_world_point("1e-400,+2", "--start") == Eigen::Vector2d(0.0, 2.0));
  for (const char* bad : {"", ",", "1", "1,2,3", ".,1", "1__0,1", "_1,1", "1_,1", "0x10,1", "1e,1", "1;5", "inf,1",
                          "nan,1", "1e400,1", "1.5f,1", "e5,1", "--1,1", "\xd9\xa1,1"}) {
    CHECK_MESSAGE(error_of([&] { parse_world_point(bad, "--goal"); }) ==
                      "--goal " + mmp::text::quoted(bad) + " is not X,Y in metres (two finite numbers)",
                  bad);
  }
}

TEST_CASE("PGM P5 and P2: bytes, comments, maxvals, 16 bits") {
  const mmp::GrayImage a = mmp::parse_pgm("P5\n# c\n3 1\n255\n" + bytes({0, 128, 255}) + "extra", "a.pgm");
  CHECK(a.width == 3);
  CHECK(a.height == 1);
  CHECK_FALSE(a.deep);
  CHECK(a.gray(0) == 0.0);
  CHECK(a.gray(1) == 128.0);
  CHECK(a.gray(2) == 255.0);
  // maxval 15: round(v / 15 * 255): 1 -> 17, 7 -> 119, 15 -> 255, 20 (above maxval) -> 255
  const mmp::GrayImage b = mmp::parse_pgm(p5(4, 1, {1, 7, 15, 20}, 15), "b.pgm");
  CHECK(b.values == std::vector<std::uint16_t>{17, 119, 255, 255});
  // maxval 2: 1 / 2 * 255 = 127.5 rounds half to even: 128
  CHECK(mmp::parse_pgm(p5(1, 1, {1}, 2), "c.pgm").values == std::vector<std::uint16_t>{128});
  // 16 bits big-endian, maxval 65535 as is; gray = v / 257
  const mmp::GrayImage d = mmp::parse_pgm(p5(2, 1, {0x01, 0x01, 0xff, 0xff}, 65535), "d.pgm");
  CHECK(d.deep);
  CHECK(d.values == std::vector<std::uint16_t>{257, 65535});
  CHECK(d.gray(0) == 1.0);
  CHECK(d.gray(1) == 255.0);
  // maxval 1000: round(v / 1000 * 65535): 500 -> 32767.5 -> 32768 (even)
  CHECK(mmp::parse_pgm(p5(1, 1, {0x01, 0xf4}, 1000), "e.pgm").values == std::vector<std::uint16_t>{32768});
  // P2: a comment joins the text either side of it (Pillow), tokens with '_'
  const mmp::GrayImage p = mmp::parse_pgm("P2 3 2 255\n0 1#x\n0 2_5 255\n# end\n7 9 junk", "p.pgm");
  CHECK(p.values == std::vector<std::uint16_t>{0, 10, 25, 255, 7, 9});
  // P2 maxval 4: round(v / 4 * 255): 1 -> 63.75 -> 64, 2 -> 127.5 -> 128 (even), 3 -> 191.25 -> 191
  CHECK(mmp::parse_pgm("P2\n3 1\n4\n1 2 3\n", "q.pgm").values == std::vector<std::uint16_t>{64, 128, 191});
  // tokens past the last pixel are not read, but one over 10 bytes ending the block is refused (Pillow)
  CHECK(mmp::parse_pgm("P2\n2 1\n255\n1 2 12345678901 ", "s.pgm").values == std::vector<std::uint16_t>{1, 2});
  CHECK(error_of([] { mmp::parse_pgm("P2\n2 1\n255\n1 2 12345678901", "s.pgm"); }) ==
        "s.pgm: PGM value token is longer than 10 bytes");
  // a header comment inside a token joins it too: "1#c\n2" is 12
  CHECK(mmp::parse_pgm("P5 1#c\n2 1 255\n" + std::string(12, 'x'), "r.pgm").width == 12);
}

TEST_CASE("PGM refusals in one line") {
  const auto err = [](const std::string& b) {
    return error_of([&] { mmp::parse_pgm(b, "i.pgm"); });
  };
  CHECK(contains(err("\x89PNG\r\n\x1a\n...."), "i.pgm: is a PNG image; mmp_plan reads PGM images only"));
  CHECK(contains(err("\x89PNG\r\n\x1a\n...."), "`mmp plan` reads PNG"));
  CHECK(contains(err("P6\n1 1\n255\nabc"), "i.pgm: is not a PGM image; mmp_plan reads PGM images only"));
  CHECK(contains(err("P5#\n1 1\n255\na"), "is not a PGM image"));
  CHECK(err("P5\n2 2\n255\nabc") == "i.pgm: PGM data ends early (2 x 2 pixels expected)");
  CHECK(err("P5\n2 1\n1000\nabc") == "i.pgm: PGM data ends early (2 x 1 pixels expected)");
  CHECK(err("P2\n2 1\n255\n1") == "i.pgm: PGM data ends early (2 x 1 pixels expected)");
  CHECK(err("P5\n2 1\n") == "i.pgm: PGM header ends early");
  CHECK(err("P5\n0 1\n255\n") == "i.pgm: PGM size 0 x 1 is not positive");
  CHECK(err("P5\n-2 1\n255\n") == "i.pgm: PGM size -2 x 1 is not positive");
  CHECK(err("P5\n1 1\n0\nx") == "i.pgm: PGM maxval 0 is not in 1..65535");
  CHECK(err("P5\n1 1\n65536\nxx") == "i.pgm: PGM maxval 65536 is not in 1..65535");
  CHECK(err("P5\n12345678901 1\n255\n") == "i.pgm: PGM header token is longer than 10 bytes");
  CHECK(err("P5\n1x 1\n255\n") == "i.pgm: PGM width '1x' is not an integer");
  CHECK(err("P2\n2 1\n255\n1 256\n") == "i.pgm: PGM value 256 is above maxval 255");
  CHECK(err("P2\n2 1\n255\n1 -1\n") == "i.pgm: PGM value -1 is negative");
  CHECK(err("P2\n2 1\n255\n1 a\n") == "i.pgm: PGM value 'a' is not an integer");
  CHECK(err("P2\n2 1\n255\n1 12345678901\n") == "i.pgm: PGM value token is longer than 10 bytes");
  CHECK(err("P5\n65537 1\n255\n") == "i.pgm: image of 65537 x 1 pixels is over the map limits (" +
                                         std::to_string(mmp::limits::kMaxSide) + " per side, " +
                                         std::to_string(mmp::limits::kMaxCells) + " cells)");
  CHECK(contains(err("P5\n65536 65536\n255\n"), "is over the map limits"));
}

TEST_CASE("ROS map: trinary thresholds at their edges, strict comparisons") {
  TempDir dir;
  // defaults occupied 0.65, free 0.196: p = (255 - v) / 255
  //   255 p=0 free; 206 p=0.19216 free; 205 p=0.19608 unknown; 128 unknown;
  //   90 p=0.64706 unknown; 89 p=0.65098 occupied; 0 occupied
  CHECK(classify(dir, p5(7, 1, {255, 206, 205, 128, 90, 89, 0}), "") == "..???BB");
  // p exactly at a threshold is unknown: v=51 p=0.8, v=204 p=0.2
  CHECK(classify(dir, p5(2, 1, {51, 204}), "occupied_thresh: 0.8\nfree_thresh: 0.2\n") == "??");
  // equal thresholds: only p == 0.8 is unknown
  CHECK(classify(dir, p5(3, 1, {50, 51, 52}), "occupied_thresh: 0.8\nfree_thresh: 0.8\n") == "B?.");
  // the first image row is cell row 0
  CHECK(classify(dir, p5(2, 2, {0, 255, 255, 255}), "") == "B.|..");
}

TEST_CASE("ROS map: negate, scale, raw, 16-bit images") {
  TempDir dir;
  // negate: p = v / 255: 0 free, 49 free, 50 unknown, 165 unknown, 166 occupied, 255 occupied
  for (const char* spelling : {"1", "true", "YES", "True"}) {
    CHECK(classify(dir, p5(6, 1, {0, 49, 50, 165, 166, 255}), std::string("negate: ") + spelling + "\n") == "..??BB");
  }
  CHECK(classify(dir, p5(6, 1, {0, 49, 50, 165, 166, 255}), "negate: no\n") == "BBB??.");
  CHECK(classify(dir, p5(7, 1, {255, 206, 205, 128, 90, 89, 0}), "mode: Scale\n") == "..???BB");
  // raw: 0 free, 100 occupied, anything else unknown; thresholds do not apply
  CHECK(classify(dir, p5(7, 1, {0, 100, 1, 99, 101, 254, 255}), "mode: RAW\nfree_thresh: 0\n") == ".B?????");
  // 16 bits: gray = v / 257; raw 100 is v = 25700 exactly
  CHECK(classify(dir, p5(3, 1, {0x64, 0x64, 0x64, 0x63, 0, 0}, 65535), "mode: raw\n") == "B?.");
  // v = 65535 gray 255 free; v = 0 occupied
  CHECK(classify(dir, p5(2, 1, {0xff, 0xff, 0, 0}, 65535), "") == ".B");
}

TEST_CASE("ROS map: refusals in the loader's order") {
  TempDir dir;
  dir.write("m.pgm", p5(2, 1, {255, 0}));
  const auto err = [&](const std::string& yaml) {
    const std::string path = dir.write("m.yaml", yaml);
    return error_of([&] { mmp::load_ros_map(path); });
  };
  const std::string y = dir.path + "/m.yaml: ";
  CHECK(err("resolution: 1\n") == y + "missing key 'image'");
  CHECK(err("image: m.pgm\noccupied_thresh: high\n") == y + "occupied_thresh must be a number");
  CHECK(err("image: m.pgm\nfree_thresh: \n") == y + "free_thresh must be a number");
  CHECK(err("image: m.pgm\nnegate: 2\n") == y + "negate must be 0 or 1 (or true/false), got '2'");
  CHECK(err("image: m.pgm\nfree_thresh: 0.7\n") == y + "need 0 <= free_thresh <= occupied_thresh <= 1");
  CHECK(err("image: m.pgm\noccupied_thresh: 1.5\n") == y + "need 0 <= free_thresh <= occupied_thresh <= 1");
  CHECK(err("image: m.pgm\nfree_thresh: .nan\n") == y + "need 0 <= free_thresh <= occupied_thresh <= 1");
  CHECK(err("image: m.pgm\nmode: ternary\n") == y + "mode must be one of trinary, scale, raw, got 'ternary'");
  CHECK(err("image: m.pgm\nmode: raw\nnegate: 1\n") ==
        y + "negate with mode raw is not supported (ROS 1 and Nav2 read it differently)");
  CHECK(err("image: m.pgm\nresolution: 0\n") == y + "resolution must be a finite number > 0, got '0'");
  CHECK(err("image: m.pgm\nresolution: -.Inf\n") == y + "resolution must be a finite number > 0, got '-.Inf'");
  CHECK(err("image: m.pgm\nresolution: x\n") == y + "resolution must be a number");
  CHECK(err("image: m.pgm\norigin: [0.0, 0.3]\n") ==
        y + "origin must be [x, y, yaw] (three finite numbers), got '[0.0, 0.3]'");
  CHECK(contains(err("image: m.pgm\norigin: [.nan, 0, 0]\n"), "origin must be [x, y, yaw]"));
  CHECK(err("image: m.pgm\nresolution: 0.1\norigin: [1.0, 2.0, 0.3]\n") ==
        y + "origin yaw 0.3 is not supported: rotate the map image");
  // the order of the checks: thresholds before mode before resolution
  CHECK(err("image: m.pgm\nmode: x\nresolution: 0\nfree_thresh: 2\n") ==
        y + "need 0 <= free_thresh <= occupied_thresh <= 1");
  CHECK(err("image: none.pgm\n") == dir.path + "/none.pgm: cannot read file (No such file or directory)");
  CHECK(err("image: \n") == y + "image must name a file, got ''");  // map_server refuses an empty name too
  dir.write("m.png", "\x89PNG\r\n\x1a\nrest");
  CHECK(contains(err("image: m.png\n"), "m.png: is a PNG image; mmp_plan reads PGM images only"));
  // yaw -0.0 and 0 are no rotation
  CHECK(mmp::load_ros_map(dir.write("z.yaml", "image: m.pgm\nresolution: 2\norigin: [1, 2, -0.0]\n")).frame);
}

TEST_CASE("ROS map: the frame, its origin and resolution, to_cell / to_world by hand") {
  TempDir dir;
  // 4 x 3, resolution 0.5, origin (-1, 2): x in [-1, 1), y in [2, 3.5)
  dir.write("f.pgm", p5(4, 3, {255, 255, 255, 0, 255, 0, 255, 255, 255, 255, 255, 255}));
  const mmp::Scene s =
      mmp::load_ros_map(dir.write("f.yaml", "image: f.pgm\nresolution: 0.5\norigin: [-1.0, 2.0, 0.0]\n"));
  CHECK(s.name == "f.yaml");
  CHECK(s.format == "ros");
  REQUIRE(s.frame);
  const mmp::MapFrame& f = *s.frame;
  CHECK(f.resolution == 0.5);
  CHECK(f.to_world(Cell(3, 0), s.name) == Eigen::Vector2d(0.75, 3.25));
  CHECK(f.to_world(Cell(0, 2), s.name) == Eigen::Vector2d(-0.75, 2.25));
  CHECK(f.to_cell(Eigen::Vector2d(-1.0, 2.0), s.name) == Cell(0, 2));   // the origin: lower-left cell
  CHECK(f.to_cell(Eigen::Vector2d(0.99, 3.49), s.name) == Cell(3, 0));  // top right
  CHECK(f.to_cell(Eigen::Vector2d(-0.5, 2.5), s.name) == Cell(1, 1));   // a corner belongs right / above
  CHECK(error_of([&] { f.to_cell(Eigen::Vector2d(1.0, 2.5), s.name); }) ==
        "world point (1, 2.5) m is outside the map f.yaml (x in [-1, 1), y in [2, 3.5))");
  CHECK(contains(error_of([&] { f.to_cell(Eigen::Vector2d(NAN, 2.5), s.name); }), "world point (nan, 2.5) m"));
  CHECK(contains(error_of([&] { f.to_cell(Eigen::Vector2d(1e308, 2.5), s.name); }), "outside the map"));
  CHECK(error_of([&] { f.to_world(Cell(4, 0), s.name); }) == "cell (4, 0) is outside the 4 x 3 map f.yaml");
  CHECK(s.grid.blocked(3, 0));
  CHECK(s.grid.blocked(1, 1));
  CHECK_FALSE(s.grid.blocked(0, 2));
  // no origin, or no resolution: no frame
  CHECK_FALSE(mmp::load_ros_map(dir.write("g.yaml", "image: f.pgm\nresolution: 0.5\n")).frame);
  CHECK_FALSE(mmp::load_ros_map(dir.write("h.yaml", "image: f.pgm\norigin: [0, 0, 0]\n")).frame);
  // load_maps dispatches .yaml and .yml, any case
  CHECK(mmp::load_maps(dir.write("i.YML", "image: f.pgm\n")).at(0).format == "ros");
}

TEST_CASE("ROS map: the unknown cells are remembered, whatever the unknown rule made of them") {
  TempDir dir;
  // 3 x 2: free, occupied, unknown (p = 0.498) / unknown, free, free.
  dir.write("u.pgm", p5(3, 2, {255, 0, 128, 128, 255, 255}));
  const std::string yaml = dir.write("u.yaml", "image: u.pgm\n");
  for (const mmp::UnknownRule rule : {mmp::UnknownRule::Blocked, mmp::UnknownRule::Free}) {
    const mmp::Scene s = mmp::load_ros_map(yaml, rule);
    CHECK(s.unknown_mask == std::vector<std::uint8_t>{0, 0, 1, 1, 0, 0});
    CHECK(s.cell_unknown(Cell(2, 0)));
    CHECK(s.cell_unknown(Cell(0, 1)));
    CHECK_FALSE(s.cell_unknown(Cell(1, 0)));  // occupied, not unknown
    CHECK_FALSE(s.cell_unknown(Cell(0, 0)));
    CHECK_FALSE(s.cell_unknown(Cell(3, 0)));  // outside the map
    CHECK_FALSE(s.cell_unknown(Cell(-1, 1)));
    CHECK(s.grid.blocked(2, 0) == (rule == mmp::UnknownRule::Blocked));
  }
  // Other formats have no unknown cells.
  const mmp::Scene plain = mmp::parse_movingai_map("type octile\nheight 1\nwidth 2\nmap\n..\n", "p.map");
  CHECK(plain.unknown_mask.empty());
  CHECK_FALSE(plain.cell_unknown(Cell(0, 0)));
}

TEST_CASE("ROS map: a border point typed as a decimal lands in the cell right of / above it") {
  // origin (-2, -1.5), resolution 0.05 (examples/rooms.yaml): -1.85 m is 0.15 / 0.05 = 3 cells
  // right of the origin exactly; the double quotient is 2.9999999999999996.
  mmp::MapFrame f;
  f.resolution = 0.05;
  f.origin = Eigen::Vector2d(-2.0, -1.5);
  f.width = 80;
  f.height = 60;
  CHECK(std::floor((-1.85 - -2.0) / 0.05) == 2);
  CHECK(f.to_cell(Eigen::Vector2d(-1.85, -1.5), "r").x() == 3);
  CHECK(f.to_cell(Eigen::Vector2d(-1.850001, -1.5), "r").x() == 2);
  CHECK(f.to_cell(Eigen::Vector2d(-2.0, -1.35), "r") == Cell(0, 56));  // 0.15 / 0.05 = 3 up: row 59 - 3
  // far apart in scale (more than 18 digits at one exponent): the double quotient
  f.origin = Eigen::Vector2d(-2.0, 1e-20);
  CHECK(f.to_cell(Eigen::Vector2d(-1.85, 0.5), "r") == Cell(3, 49));
}

TEST_CASE("ROS map: NUL in the image name, the YAML cap, a world extent past the doubles") {
  TempDir dir;
  dir.write("f.pgm", p5(2, 1, {255, 255}));
  CHECK(error_of([&] { mmp::load_ros_map(dir.write("n.yaml", "image: \"f.pgm\\0.png\"\n")); }) ==
        dir.path + "/n.yaml: image name holds a NUL byte");
  CHECK(contains(error_of([&] { mmp::read_file(dir.path + "/f.pgm" + std::string(1, '\0') + "x"); }),
                 "/f.pgm\\x00x': the file name holds a NUL byte"));
  const std::string big = dir.write("big.yaml", "image: f.pgm\n" + std::string(mmp::limits::kMaxYamlBytes, '#'));
  CHECK(error_of([&] { mmp::load_ros_map(big); }) ==
        big + ": file is larger than the limit of " + std::to_string(mmp::limits::kMaxYamlBytes) + " bytes");
  CHECK(contains(error_of([&] { mmp::load_ros_map(dir.write("o.yaml", "image: f.pgm\nresolution: 1e308\n")); }),
                 "o.yaml: the map's world extent is not finite"));
  CHECK(mmp::load_ros_map(dir.write("p.yaml", "image: f.pgm\nresolution: 1e307\n")).grid.width() == 2);
}

TEST_CASE("ROS image path as os.path.join(os.path.dirname(yaml), image)") {
  CHECK(mmp::ros_image_path("/a/b/m.yaml", "m.pgm") == "/a/b/m.pgm");
  CHECK(mmp::ros_image_path("m.yaml", "m.pgm") == "m.pgm");
  CHECK(mmp::ros_image_path("/m.yaml", "m.pgm") == "/m.pgm");
  CHECK(mmp::ros_image_path("a//m.yaml", "m.pgm") == "a/m.pgm");
  CHECK(mmp::ros_image_path("a/m.yaml", "/abs/m.pgm") == "/abs/m.pgm");
  CHECK(mmp::ros_image_path("a/m.yaml", "../x/m.pgm") == "a/../x/m.pgm");
}
