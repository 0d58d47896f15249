// The paper's JSON maps: the LLM-A* environment list, the MMP-A* query file
// and our scene file (dataset_json.hpp).
#include "mmp/dataset_json.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "mmp/errors.hpp"
#include "mmp/limits.hpp"
#include "mmp/loader_text.hpp"
#include "mmp/obstacles.hpp"

namespace mmp {

using loader::base_name;
using loader::fail;
using nlohmann::json;

namespace {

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

}  // namespace mmp
