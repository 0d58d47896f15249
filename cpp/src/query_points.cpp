// Points from command-line flags and the query --map-index / --query-index
// pick (query_points.hpp).
#include "mmp/query_points.hpp"

#include <cstdlib>

#include "mmp/errors.hpp"
#include "mmp/loader_text.hpp"

namespace mmp {

using loader::parse_int_token;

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
