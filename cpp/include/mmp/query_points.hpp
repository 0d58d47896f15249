#pragma once
// Naming a query on the command line: points as flags give them, and the
// scene and query that --map-index and --query-index pick (mmp_plan and
// `mmp plan` read the flags alike).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "mmp/grid.hpp"

namespace mmp {

// Which scene and which of its queries the flags --map-index M and
// --query-index N name, given each scene's query count (-1 = flag absent):
// N counts across all scenes unless M picks one; neither = scene 0, query 0
// (which need not exist: the caller then needs --start and --goal). Throws
// InputError naming `source` when M or N is out of range.
struct QueryLocation {
  std::size_t scene = 0;
  std::size_t query = 0;
};
QueryLocation locate_query(const std::vector<std::size_t>& query_counts, std::int64_t map_index,
                           std::int64_t query_index, const std::string& source);

// Parses "X,Y" and "X,Y;X,Y;..." (for command-line flags).
Cell parse_point(const std::string& text, const std::string& what);
std::vector<Cell> parse_points(const std::string& text, const std::string& what);

}  // namespace mmp
