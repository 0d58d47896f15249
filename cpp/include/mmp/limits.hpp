#pragma once
// Explicit size limits, checked where input enters, so that no size
// arithmetic downstream can overflow and no request can exhaust memory by
// accident. The search needs about 17 bytes per cell (see search.hpp).
#include <cstdint>

namespace mmp::limits {

inline constexpr std::int64_t kMaxSide = 65536;            // cells per side
inline constexpr std::int64_t kMaxCells = std::int64_t{1} << 27;  // 134M cells, ~2.3 GB to search
inline constexpr std::int64_t kMaxWaypoints = 100000;
inline constexpr std::int64_t kMaxObstacles = 100000;
inline constexpr std::int64_t kMaxPolygonVertices = 100000;
inline constexpr std::int64_t kMaxBarriers = 10000000;
inline constexpr std::int64_t kMaxFileBytes = std::int64_t{1} << 30;  // 1 GiB

}  // namespace mmp::limits
