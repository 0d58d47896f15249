#include "mmp/io.hpp"

#include <sys/stat.h>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "mmp/errors.hpp"
#include "mmp/limits.hpp"
#include "mmp/message_text.hpp"

namespace mmp {

using nlohmann::json;

namespace {

[[noreturn]] void fail(const std::string& source, const std::string& what) { throw InputError(source + ": " + what); }

json parse_json(const std::string& text, const std::string& source) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    // nlohmann's message names the byte; keep only its first line.
    std::string msg = e.what();
    const auto pos = msg.find("parse error");
    if (pos != std::string::npos) msg = msg.substr(pos);
    fail(source, "invalid JSON (" + msg + ")");
  } catch (const json::exception&) {
    // Found by fuzz_llm_astar_env: a number too large for a double ("1e999")
    // raises out_of_range.406, not parse_error, and escaped as a crash.
    fail(source, "invalid JSON (a number is too large)");
  }
}

// A short printable form of a JSON value for error messages. json::dump
// throws type_error.316 on a string with invalid UTF-8; the parser rejects
// such strings today, but error paths must not depend on that.
std::string brief(const json& v) {
  std::string s = v.dump(-1, ' ', false, json::error_handler_t::replace);
  if (s.size() > 40) s = s.substr(0, 40) + "...";
  return s;
}

// An integer-valued JSON number within +-1e9 (integral floats like 5.0 are accepted).
std::int64_t as_int(const json& v, const std::string& source, const std::string& what) {
  // is_number_integer() is also true for unsigned values, and get<int64_t>
  // wraps those above INT64_MAX (18446744073709551615 read as -1): check
  // unsigned first.
  if (v.is_number_unsigned()) {
    const std::uint64_t x = v.get<std::uint64_t>();
    if (x > static_cast<std::uint64_t>(limits::kMaxCoordinate)) fail(source, what + " is out of range");
    return static_cast<std::int64_t>(x);
  }
  if (v.is_number_integer()) {
    const std::int64_t x = v.get<std::int64_t>();
    if (x > limits::kMaxCoordinate || x < -limits::kMaxCoordinate) fail(source, what + " is out of range");
    return x;
  }
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (std::isfinite(d) && std::floor(d) == d) {
      if (std::abs(d) <= static_cast<double>(limits::kMaxCoordinate)) return static_cast<std::int64_t>(d);
      fail(source, what + " is out of range");
    }
    fail(source, what + " must be an integer, got " + brief(v));
  }
  fail(source, what + " must be an integer, got " + brief(v));
}

double as_double(const json& v, const std::string& source, const std::string& what) {
  if (!v.is_number()) fail(source, what + " must be a number, got " + brief(v));
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(source, what + " must be finite");
  return d;
}

const json& member(const json& obj, const char* key, const std::string& source, const std::string& where) {
  const auto it = obj.find(key);
  if (it == obj.end()) fail(source, where + "missing key '" + key + "'");
  return *it;
}

Cell as_point(const json& v, const std::string& source, const std::string& what) {
  if (!v.is_array() || v.size() != 2) fail(source, what + " must be a list [x, y]");
  return Cell(static_cast<std::int32_t>(as_int(v[0], source, what + "[0]")),
              static_cast<std::int32_t>(as_int(v[1], source, what + "[1]")));
}

std::vector<Barrier> as_barriers(const json& v, const std::string& source, const std::string& what) {
  if (!v.is_array()) fail(source, what + " must be a list");
  if (static_cast<std::int64_t>(v.size()) > limits::kMaxBarriers) fail(source, what + " has too many entries");
  std::vector<Barrier> out;
  out.reserve(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string name = what + "[" + std::to_string(i) + "]";
    if (!v[i].is_array() || v[i].size() != 3) fail(source, name + " must be a list of 3 integers");
    Barrier b;
    b.line = static_cast<std::int32_t>(as_int(v[i][0], source, name + "[0]"));
    b.from = static_cast<std::int32_t>(as_int(v[i][1], source, name + "[1]"));
    b.to = static_cast<std::int32_t>(as_int(v[i][2], source, name + "[2]"));
    out.push_back(b);
  }
  return out;
}

std::int32_t range_end(const json& obj, const char* key, const std::string& source, const std::string& where) {
  const json& r = member(obj, key, source, where);
  if (!r.is_array() || r.size() != 2) fail(source, where + key + " must be a list [0, size]");
  const std::int64_t lo = as_int(r[0], source, where + key + "[0]");
  const std::int64_t hi = as_int(r[1], source, where + key + "[1]");
  if (lo != 0) fail(source, where + key + " must start at 0");
  if (hi < 3) fail(source, where + key + " size " + std::to_string(hi) + " is too small (at least 3 with borders)");
  if (hi > limits::kMaxSide)
    fail(source,
         where + key + " size " + std::to_string(hi) + " exceeds the limit " + std::to_string(limits::kMaxSide));
  return static_cast<std::int32_t>(hi);
}

IrregularObstacle as_obstacle(const json& v, std::int32_t width, std::int32_t height, const std::string& source,
                              const std::string& what) {
  if (!v.is_object()) fail(source, what + " must be an object");
  const json& type = member(v, "type", source, what + ": ");
  if (!type.is_string()) fail(source, what + ".type must be a string");
  const std::string kind = type.get<std::string>();
  try {
    if (kind == "polygon") {
      const json& verts = member(v, "vertices", source, what + ": ");
      if (!verts.is_array()) fail(source, what + ".vertices must be a list of [x, y]");
      if (static_cast<std::int64_t>(verts.size()) > limits::kMaxPolygonVertices)
        fail(source, what + " has too many vertices");
      std::vector<Eigen::Vector2d> pts;
      for (std::size_t i = 0; i < verts.size(); ++i) {
        const std::string name = what + ".vertices[" + std::to_string(i) + "]";
        if (!verts[i].is_array() || verts[i].size() != 2) fail(source, name + " must be [x, y]");
        pts.emplace_back(as_double(verts[i][0], source, name), as_double(verts[i][1], source, name));
      }
      return make_polygon(std::move(pts), width, height);
    }
    if (kind == "circle") {
      const json& c = member(v, "center", source, what + ": ");
      if (!c.is_array() || c.size() != 2) fail(source, what + ".center must be [x, y]");
      const Eigen::Vector2d center(as_double(c[0], source, what + ".center"),
                                   as_double(c[1], source, what + ".center"));
      return make_circle(center, as_double(member(v, "radius", source, what + ": "), source, what + ".radius"), width,
                         height);
    }
    if (kind == "mask") {
      const json& cells = member(v, "cells", source, what + ": ");
      if (!cells.is_array()) fail(source, what + ".cells must be a list of [x, y]");
      std::vector<Cell> pts;
      pts.reserve(cells.size());
      for (std::size_t i = 0; i < cells.size(); ++i) {
        pts.push_back(as_point(cells[i], source, what + ".cells[" + std::to_string(i) + "]"));
      }
      return make_mask(pts, width, height);
    }
  } catch (const InputError& e) {
    const std::string msg = e.what();
    if (msg.rfind(source, 0) == 0) throw;
    fail(source, what + ": " + msg);
  }
  fail(source, what + ".type '" + kind + "' is not one of polygon, circle, mask");
}

// The common part of all barrier formats: size, border, barriers, obstacles.
Scene barrier_scene(const json& obj, const std::string& source, const std::string& where, Compat compat) {
  if (!obj.is_object()) fail(source, where + "a map must be a JSON object");
  Scene scene;
  const std::int32_t width = range_end(obj, "range_x", source, where);
  const std::int32_t height = range_end(obj, "range_y", source, where);
  try {
    scene.grid = Grid(width, height);
  } catch (const InputError& e) {
    fail(source, where + e.what());
  }
  scene.grid.block_border();
  scene.has_barriers = true;
  const auto hb = obj.find("horizontal_barriers");
  if (hb != obj.end()) scene.horizontal = as_barriers(*hb, source, where + "horizontal_barriers");
  const auto vb = obj.find("vertical_barriers");
  if (vb != obj.end()) scene.vertical = as_barriers(*vb, source, where + "vertical_barriers");
  scene.compat = compat;
  // Compat rule 1: the published code never blocks anything for a barrier
  // whose ends coincide.
  const auto present = [&](const Barrier& b) {
    return compat != Compat::LlmAstar || b.from != b.to;
  };
  for (const Barrier& b : scene.horizontal) {
    if (present(b)) block_horizontal(scene.grid, b);
  }
  for (const Barrier& b : scene.vertical) {
    if (present(b)) block_vertical(scene.grid, b);
  }
  const auto io = obj.find("irregular_obstacles");
  if (io != obj.end()) {
    if (!io->is_array()) fail(source, where + "irregular_obstacles must be a list");
    if (static_cast<std::int64_t>(io->size()) > limits::kMaxObstacles)
      fail(source, where + "too many irregular obstacles");
    std::int64_t total_cells = 0;
    for (std::size_t i = 0; i < io->size(); ++i) {
      scene.irregular.push_back(
          as_obstacle((*io)[i], width, height, source, where + "irregular_obstacles[" + std::to_string(i) + "]"));
      // Each obstacle keeps its rasterised cells: many map-sized shapes in a
      // small file would otherwise need gigabytes.
      total_cells += static_cast<std::int64_t>(scene.irregular.back().cells.size());
      if (total_cells > limits::kMaxObstacleCells) {
        fail(source, where + "irregular obstacles cover more than " + std::to_string(limits::kMaxObstacleCells) +
                         " cells in all");
      }
      block_obstacle(scene.grid, scene.irregular.back());
    }
  }
  const auto id = obj.find("id");
  if (id != obj.end()) scene.name = id->is_string() ? id->get<std::string>() : brief(*id);
  return scene;
}

void add_start_goal_list(const json& obj, Scene& scene, const std::string& source, const std::string& where) {
  const auto sg = obj.find("start_goal");
  if (sg == obj.end()) return;
  if (!sg->is_array()) fail(source, where + "start_goal must be a list");
  for (std::size_t i = 0; i < sg->size(); ++i) {
    const std::string name = where + "start_goal[" + std::to_string(i) + "]";
    const json& q = (*sg)[i];
    if (!q.is_array() || q.size() < 2) fail(source, name + " must be [start, goal, ...]");
    Query query;
    query.start = as_point(q[0], source, name + "[0]");
    query.goal = as_point(q[1], source, name + "[1]");
    scene.queries.push_back(query);
  }
}

// A map object's queries: its start and goal (a query file's), then its
// start_goal list (an environment list's); an object of either kind may hold both.
void add_queries(const json& obj, Scene& scene, const std::string& source, const std::string& where) {
  const auto s = obj.find("start");
  const auto g = obj.find("goal");
  if ((s == obj.end()) != (g == obj.end())) fail(source, where + "start and goal must be given together");
  if (s != obj.end()) {
    Query q;
    q.start = as_point(*s, source, where + "start");
    q.goal = as_point(*g, source, where + "goal");
    scene.queries.push_back(q);
  }
  add_start_goal_list(obj, scene, source, where);
}

std::string base_name(const std::string& path) {
  const auto slash = path.find_last_of("/\\");
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

std::string dir_name(const std::string& path) {
  const auto slash = path.find_last_of("/\\");
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

std::string lower_extension(const std::string& path) {
  const std::string base = base_name(path);
  const auto dot = base.find_last_of('.');
  if (dot == std::string::npos) return "";
  std::string ext = base.substr(dot);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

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

std::int64_t parse_int_token(const std::string& token, const std::string& source, const std::string& what) {
  if (token.empty() || token.size() > 10) fail(source, what + " '" + token.substr(0, 20) + "' is not an integer");
  std::size_t pos = 0;
  std::int64_t v = 0;
  try {
    v = std::stoll(token, &pos);
  } catch (...) {
    fail(source, what + " '" + token + "' is not an integer");
  }
  if (pos != token.size()) fail(source, what + " '" + token + "' is not an integer");
  return v;
}

}  // namespace

std::vector<Scene> parse_llm_astar_environments(const std::string& text, const std::string& source, Compat compat) {
  const json doc = parse_json(text, source);
  if (!doc.is_array()) fail(source, "an environment list must be a JSON list of maps");
  std::vector<Scene> scenes;
  scenes.reserve(doc.size());
  for (std::size_t i = 0; i < doc.size(); ++i) {
    const std::string where = "map " + std::to_string(i) + ": ";
    Scene scene = barrier_scene(doc[i], source, where, compat);
    if (scene.name.empty()) scene.name = "map_" + std::to_string(i);
    scene.format = "llm-astar";
    // A list of query objects (start and goal each) is read as one: each its map and query.
    add_queries(doc[i], scene, source, where);
    scenes.push_back(std::move(scene));
  }
  return scenes;
}

Scene parse_query_json(const std::string& text, const std::string& source, Compat compat) {
  const json doc = parse_json(text, source);
  if (!doc.is_object()) fail(source, "a query file must be a JSON object");
  Scene scene = barrier_scene(doc, source, "", compat);
  scene.format = scene.irregular.empty() ? "query" : "scene";
  if (scene.name.empty()) scene.name = base_name(source);
  add_queries(doc, scene, source, "");
  return scene;
}

std::vector<Scene> parse_json_maps(const std::string& text, const std::string& source, Compat compat) {
  // Peek at the first non-space character to choose the format.
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '[') return parse_llm_astar_environments(text, source, compat);
  std::vector<Scene> one;
  one.push_back(parse_query_json(text, source, compat));
  return one;
}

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

std::string read_file(const std::string& path, std::int64_t max_bytes) {
  // A name cut at a NUL would open another file (the C API ends names there);
  // quoted, so that the message itself holds no NUL.
  if (path.find('\0') != std::string::npos) fail(text::quoted(path, 4096), "the file name holds a NUL byte");
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) fail(path, std::string("cannot read file (") + std::strerror(errno) + ")");
  if (S_ISDIR(st.st_mode)) fail(path, "is a directory, not a map file");
  if (!S_ISREG(st.st_mode)) fail(path, "not a regular file");
  const std::string too_large = "file is larger than the limit of " + std::to_string(max_bytes) + " bytes";
  if (st.st_size > max_bytes) fail(path, too_large);  // before anything is read
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, std::string("cannot read file (") + std::strerror(errno) + ")");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) fail(path, "cannot read file");
  if (size > max_bytes) fail(path, too_large);  // it grew since stat
  in.seekg(0, std::ios::beg);
  std::string text(static_cast<std::size_t>(size), '\0');
  in.read(text.data(), size);
  if (!in) fail(path, "cannot read file");
  return text;
}

std::vector<Scene> load_maps(const std::string& path, Compat compat, UnknownRule unknown) {
  if (path.find('\0') != std::string::npos) fail(text::quoted(path, 4096), "the file name holds a NUL byte");
  const std::string ext = lower_extension(path);
  if (ext == ".yaml" || ext == ".yml") {
    std::vector<Scene> one;
    one.push_back(load_ros_map(path, unknown));
    one.back().compat = compat;  // no barriers: the mode is only recorded
    return one;
  }
  if (ext == ".json") return parse_json_maps(read_file(path), path, compat);
  if (ext == ".map") {
    std::vector<Scene> one;
    one.push_back(parse_movingai_map(read_file(path), path));
    one.back().compat = compat;  // no barriers: the mode changes nothing but is recorded
    return one;
  }
  if (ext == ".scen") {
    const ScenarioFile scen = parse_movingai_scen(read_file(path), path);
    if (scen.map_name.empty()) fail(path, "scenario file has no entries");
    const std::string map_path = dir_name(path) + "/" + base_name(scen.map_name);
    Scene scene = parse_movingai_map(read_file(map_path), map_path);
    if (scene.grid.width() != scen.map_width || scene.grid.height() != scen.map_height) {
      fail(path, "scenario is for a " + std::to_string(scen.map_width) + " x " + std::to_string(scen.map_height) +
                     " map but " + map_path + " is " + std::to_string(scene.grid.width()) + " x " +
                     std::to_string(scene.grid.height()));
    }
    scene.queries = scen.queries;
    scene.compat = compat;
    std::vector<Scene> one;
    one.push_back(std::move(scene));
    return one;
  }
  fail(path, "unsupported map format '" + ext +
                 "' (the core reads .json, .map, .scen and ROS .yaml/.yml; images load from Python)");
}

Diagonal format_diagonal(const std::string& format) {
  if (format == "movingai" || format == "ros" || format == "image") return Diagonal::NoCornerCut;
  return Diagonal::Always;
}

Cell parse_point(const std::string& text, const std::string& what) {
  const auto comma = text.find(',');
  if (comma == std::string::npos) throw InputError(what + " '" + text + "' must be X,Y");
  const auto trim = [](std::string s) {
    const auto a = s.find_first_not_of(" \t");
    const auto b = s.find_last_not_of(" \t");
    return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
  };
  try {
    const std::int64_t x = parse_int_token(trim(text.substr(0, comma)), what, "x");
    const std::int64_t y = parse_int_token(trim(text.substr(comma + 1)), what, "y");
    if (std::llabs(x) > 1000000000 || std::llabs(y) > 1000000000) throw InputError(what + " is out of range");
    return Cell(static_cast<std::int32_t>(x), static_cast<std::int32_t>(y));
  } catch (const InputError&) {
    throw InputError(what + " '" + text + "' must be X,Y with integer coordinates");
  }
}

std::vector<Cell> parse_points(const std::string& text, const std::string& what) {
  std::vector<Cell> out;
  std::size_t begin = 0;
  while (begin <= text.size()) {
    const auto end = text.find(';', begin);
    const std::string part = text.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    if (part.find_first_not_of(" \t") != std::string::npos) {
      out.push_back(parse_point(part, what + " " + std::to_string(out.size() + 1)));
    }
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  return out;
}

QueryLocation locate_query(const std::vector<std::size_t>& query_counts, std::int64_t map_index,
                           std::int64_t query_index, const std::string& source) {
  if (query_counts.empty()) throw InputError(source + ": the file holds no map");
  QueryLocation at;
  if (map_index >= 0) {
    if (static_cast<std::uint64_t>(map_index) >= query_counts.size()) {
      throw InputError("--map-index " + std::to_string(map_index) + " is out of range: " + source + " holds " +
                       std::to_string(query_counts.size()) + " maps");
    }
    at.scene = static_cast<std::size_t>(map_index);
    if (query_index >= 0) {
      if (static_cast<std::uint64_t>(query_index) >= query_counts[at.scene]) {
        throw InputError("--query-index " + std::to_string(query_index) + " is out of range: map " +
                         std::to_string(map_index) + " of " + source + " has " +
                         std::to_string(query_counts[at.scene]) + " queries");
      }
      at.query = static_cast<std::size_t>(query_index);
    }
    return at;
  }
  if (query_index < 0) return at;
  std::uint64_t remaining = static_cast<std::uint64_t>(query_index), total = 0;
  for (std::size_t s = 0; s < query_counts.size(); ++s) {
    if (remaining < query_counts[s]) {
      at.scene = s;
      at.query = static_cast<std::size_t>(remaining);
      return at;
    }
    remaining -= query_counts[s];
    total += query_counts[s];
  }
  throw InputError("--query-index " + std::to_string(query_index) + " is out of range: " + source + " holds " +
                   std::to_string(total) + " queries");
}

}  // namespace mmp
