// MovingAI benchmark maps and scenarios (movingai.hpp).
#include "mmp/movingai.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "mmp/errors.hpp"
#include "mmp/limits.hpp"
#include "mmp/loader_text.hpp"
#include "mmp/message_text.hpp"

namespace mmp {

using loader::base_name;
using loader::fail;
using loader::parse_int_token;

namespace {

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::string line;
  std::istringstream in(text);
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  return lines;
}

}  // namespace

Scene parse_movingai_map(const std::string& text, const std::string& source) {
  // A byte order mark is invisible in a message: name it.
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) {
    fail(source, "line 1 starts with a byte order mark (U+FEFF): a MovingAI .map is plain ASCII");
  }
  const std::vector<std::string> lines = split_lines(text);
  std::int64_t width = -1, height = -1;
  std::size_t i = 0;
  for (; i < lines.size(); ++i) {
    std::istringstream in(lines[i]);
    std::string key, value;
    in >> key;
    if (key.empty()) continue;
    if (key == "map") break;
    in >> value;
    if (key == "type") {
      if (value != "octile")
        fail(source, "line " + std::to_string(i + 1) + ": map type '" + value + "' is not 'octile'");
    } else if (key == "height") {
      height = parse_int_token(value, source, "line " + std::to_string(i + 1) + ": height");
    } else if (key == "width") {
      width = parse_int_token(value, source, "line " + std::to_string(i + 1) + ": width");
    } else {
      fail(source, "line " + std::to_string(i + 1) + ": unexpected header " + text::quoted(key, 20));
    }
  }
  if (i == lines.size()) fail(source, "missing 'map' line: not a MovingAI .map file");
  if (width <= 0 || height <= 0) fail(source, "header must give positive width and height");
  Scene scene;
  try {
    scene.grid = Grid(width, height);
  } catch (const InputError& e) {
    fail(source, e.what());
  }
  scene.format = "movingai";
  scene.name = base_name(source);
  for (std::int64_t y = 0; y < height; ++y) {
    const std::size_t li = i + 1 + static_cast<std::size_t>(y);
    if (li >= lines.size()) {
      fail(source, "truncated: " + std::to_string(height) + " rows expected, " + std::to_string(y) + " found");
    }
    const std::string& row = lines[li];
    // Terrain is ASCII: a multi-byte character would be counted as several
    // cells below, so name the byte instead.
    for (std::size_t x = 0; x < row.size(); ++x) {
      if (static_cast<unsigned char>(row[x]) >= 0x80) {
        fail(source, "row " + std::to_string(y) + " (line " + std::to_string(li + 1) + "): non-ASCII byte at column " +
                         std::to_string(x) + " (terrain is one ASCII character a cell)");
      }
    }
    if (static_cast<std::int64_t>(row.size()) != width) {
      fail(source, "row " + std::to_string(y) + " (line " + std::to_string(li + 1) + ") has " +
                       std::to_string(row.size()) + " characters, expected " + std::to_string(width));
    }
    for (std::int64_t x = 0; x < width; ++x) {
      const char c = row[static_cast<std::size_t>(x)];
      switch (c) {
        case '.':
        case 'G': break;
        case '@':
        case 'O':
        case 'T':
        case 'S':
        case 'W': scene.grid.set_blocked(x, y); break;
        default:
          fail(source, "row " + std::to_string(y) + " column " + std::to_string(x) + ": unknown terrain character");
      }
    }
  }
  // Rows past `height` would be dropped unseen: the header or the rows are wrong.
  for (std::size_t li = i + 1 + static_cast<std::size_t>(height); li < lines.size(); ++li) {
    if (lines[li].find_first_not_of(" \t") != std::string::npos) {
      fail(source, "line " + std::to_string(li + 1) + ": more rows than the header's height " + std::to_string(height));
    }
  }
  return scene;
}

ScenarioFile parse_movingai_scen(const std::string& text, const std::string& source) {
  const std::vector<std::string> lines = split_lines(text);
  ScenarioFile out;
  std::size_t i = 0;
  while (i < lines.size() && lines[i].find_first_not_of(" \t") == std::string::npos) ++i;
  if (i == lines.size() || lines[i].rfind("version", 0) != 0) fail(source, "first line must be 'version 1'");
  for (++i; i < lines.size(); ++i) {
    if (lines[i].find_first_not_of(" \t") == std::string::npos) continue;
    std::istringstream in(lines[i]);
    std::vector<std::string> f;
    for (std::string tok; in >> tok;) f.push_back(tok);
    const std::string where = "line " + std::to_string(i + 1);
    if (f.size() != 9)
      fail(source,
           where + ": expected 9 fields (bucket map w h sx sy gx gy length), found " + std::to_string(f.size()));
    // A .scen is one map's scenario: an entry naming another map (by the base
    // name the loader looks up) would be searched on the wrong map.
    if (out.map_name.empty()) {
      out.map_name = f[1];
      out.map_line = i + 1;
    } else if (base_name(f[1]) != base_name(out.map_name)) {
      fail(source, where + ": entry names map " + text::quoted(f[1], 60) + " but line " + std::to_string(out.map_line) +
                       " names " + text::quoted(out.map_name, 60) + ": a .scen must name one map");
    }
    const auto num = [&](int k, const char* what) {
      return parse_int_token(f[k], source, where + ": " + what);
    };
    const std::int64_t w = num(2, "map width"), h = num(3, "map height");
    // Tokens of up to 10 digits exceed int32: range-check before narrowing
    // (9999999999 or 4294967297 would otherwise wrap to another cell).
    if (w <= 0 || h <= 0 || w > limits::kMaxSide || h > limits::kMaxSide) {
      fail(source, where + ": map size " + std::to_string(w) + " x " + std::to_string(h) + " is not within 1.." +
                       std::to_string(limits::kMaxSide));
    }
    const auto coord = [&](int k, const char* what) {
      const std::int64_t v = num(k, what);
      if (v < -limits::kMaxCoordinate || v > limits::kMaxCoordinate) {
        fail(source, where + ": " + what + " " + std::to_string(v) + " is out of range");
      }
      return static_cast<std::int32_t>(v);
    };
    if (out.map_width == 0) {
      out.map_width = static_cast<std::int32_t>(w);
      out.map_height = static_cast<std::int32_t>(h);
    } else if (w != out.map_width || h != out.map_height) {
      fail(source, where + ": map size " + std::to_string(w) + " x " + std::to_string(h) + " differs from line " +
                       std::to_string(out.map_line) + "'s " + std::to_string(out.map_width) + " x " +
                       std::to_string(out.map_height));
    }
    Query q;
    q.start = Cell(coord(4, "start x"), coord(5, "start y"));
    q.goal = Cell(coord(6, "goal x"), coord(7, "goal y"));
    char* end = nullptr;
    errno = 0;
    q.optimal_length = std::strtod(f[8].c_str(), &end);
    if (end == f[8].c_str() || *end != '\0' || errno != 0 || !std::isfinite(q.optimal_length) || q.optimal_length < 0) {
      fail(source, where + ": optimal length '" + f[8].substr(0, 20) + "' is not a non-negative number");
    }
    out.queries.push_back(q);
  }
  return out;
}

}  // namespace mmp
