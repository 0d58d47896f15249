#pragma once
// What the map loaders share (dataset_json.cpp, movingai.cpp, map_files.cpp,
// query_points.cpp): the one-line error, a path's base name, an integer token.
#include <cstddef>
#include <cstdint>
#include <string>

#include "mmp/errors.hpp"

namespace mmp::loader {

// InputError "SOURCE: WHAT".
[[noreturn]] inline void fail(const std::string& source, const std::string& what) {
  throw InputError(source + ": " + what);
}

inline std::string base_name(const std::string& path) {
  const auto slash = path.find_last_of("/\\");
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// A decimal integer of at most 10 characters (MovingAI headers and fields, point flags).
inline std::int64_t parse_int_token(const std::string& token, const std::string& source, const std::string& what) {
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

}  // namespace mmp::loader
