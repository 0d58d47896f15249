#pragma once
// Explicit size limits, checked where input enters, so that no size
// arithmetic downstream can overflow and no request can exhaust memory by
// accident. The search needs at most 10 bytes per cell (see search.hpp).
//
// Where each is enforced (cpp/tests/test_limits.cpp checks every one):
//  - kMaxSide, kMaxCells: Grid's constructor (every loader and the bindings
//    build a Grid), so W * H and the padded (W + 2) * (H + 2) fit in 32 bits;
//    also parse_pgm (pgm.cpp), before a PGM's pixels are allocated (tested
//    in cpp/tests/test_ros_map.cpp);
//  - kMaxGridBytes: the same place, for the bytes a search would need;
//  - kMaxWaypoints: Searcher::search;
//  - kMaxObstacles, kMaxObstacleCells: the scene loader (dataset_json.cpp);
//  - kMaxPolygonVertices, kMaxMaskCells: make_polygon, make_mask;
//  - kMaxBarriers: the barrier lists (dataset_json.cpp);
//  - kMaxFileBytes: read_file;
//  - kMaxYamlBytes: read_ros_map_yaml, on the file's size before it is read
//    (a map_server YAML is under a kilobyte);
//  - kMaxYamlDepth, kMaxYamlNodes: parse_ros_map_yaml (ros_map_yaml.cpp),
//    counted on the parser's events before yaml-cpp builds the document
//    (these three tested in cpp/tests/test_ros_map.cpp);
//  - kMaxIndent: mmp_plan's --indent (cpp/apps/mmp_plan/plan_args.cpp; tested by ctest
//    mmp_plan_rejects_large_indent and tests/cli/test_end_to_end.py).
// Coordinates read from files are integers within +-kMaxCoordinate (or finite
// doubles within +-kMaxCoordinate for shapes), so differences and squares of
// them fit in int64 and double exactly.
//
// Fuzzing builds (-DMMP_FUZZ_LIMITS, cpp/fuzz/) use smaller limits so that one
// input cannot take seconds; the checks are the same code.
#include <cstdint>

namespace mmp::limits {

#if defined(MMP_FUZZ_LIMITS)
inline constexpr std::int64_t kMaxSide = 1024;
inline constexpr std::int64_t kMaxCells = std::int64_t{1} << 18;
inline constexpr std::int64_t kMaxWaypoints = 256;
inline constexpr std::int64_t kMaxObstacles = 64;
inline constexpr std::int64_t kMaxPolygonVertices = 256;
inline constexpr std::int64_t kMaxBarriers = 4096;
inline constexpr std::int64_t kMaxFileBytes = std::int64_t{1} << 20;
#else
inline constexpr std::int64_t kMaxSide = 65536;                   // cells per side
inline constexpr std::int64_t kMaxCells = std::int64_t{1} << 27;  // 134M cells, ~1.3 GB to search
inline constexpr std::int64_t kMaxWaypoints = 100000;
inline constexpr std::int64_t kMaxObstacles = 100000;
inline constexpr std::int64_t kMaxPolygonVertices = 100000;
inline constexpr std::int64_t kMaxBarriers = 10000000;
inline constexpr std::int64_t kMaxFileBytes = std::int64_t{1} << 30;  // 1 GiB
#endif
// A ROS map YAML: seven keys and a three-number origin, under a kilobyte as
// map_server writes them. yaml-cpp recurses a few frames per nesting level
// (its own guard stops only at 2000 levels) and allocates a node object per
// scalar, collection and alias, so the reader refuses a document nested
// deeper or holding more nodes than these before yaml-cpp builds it: the
// stack and memory it needs stay small whatever the text (an alias is one
// node: nothing is expanded).
inline constexpr std::int64_t kMaxYamlBytes = std::int64_t{1} << 20;  // 1 MiB
inline constexpr std::int64_t kMaxYamlDepth = 32;                     // collections inside collections
inline constexpr std::int64_t kMaxYamlNodes = 10000;                  // scalars, collections and aliases
// Bytes a search needs per cell at most: grid byte, status byte, 8-byte g.
inline constexpr std::int64_t kBytesPerCell = 10;
inline constexpr std::int64_t kMaxGridBytes = kMaxCells * kBytesPerCell;
// All irregular obstacles of one scene together store at most this many
// rasterised cells (8 bytes each: 128 MiB), so that a small file listing many
// map-sized shapes cannot exhaust memory.
#if defined(MMP_FUZZ_LIMITS)
inline constexpr std::int64_t kMaxObstacleCells = kMaxCells;
#else
inline constexpr std::int64_t kMaxObstacleCells = std::int64_t{1} << 24;
#endif
inline constexpr std::int64_t kMaxMaskCells = kMaxCells;
inline constexpr std::int64_t kMaxCoordinate = 1000000000;
// mmp_plan --indent: JSON indentation in spaces. nlohmann's dump keeps an
// indent buffer that a huge width overruns (--indent 23622 crashed), and a
// value past INT_MAX wrapped to a negative int; 16 is plenty to read.
inline constexpr std::int64_t kMaxIndent = 16;

}  // namespace mmp::limits
