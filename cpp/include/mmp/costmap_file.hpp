#pragma once
// A saved costmap as the search's travel costs (docs/design.md section 14.3):
// an 8-bit image of Nav2's 0..255 cell costs, one pixel per map cell, row 0 the
// image's top row (as the map's own image), read as Nav2's costmap and Smac 2D
// planner read the values:
//  - 254 (lethal) and 253 (inscribed: the robot would touch an obstacle) block;
//  - 255 (unknown) blocks under UnknownRule::Blocked, costs 1 under Free;
//  - 0 (free) costs 1;
//  - 1..252 cost 1 + cost_travel_multiplier * c / 252 (Smac 2D's scaling).
// The map's own blocked cells stay blocked whatever the costmap says.
//
// The file is a PGM (P2 or P5) of maxval 255, at most limits::kMaxFileBytes,
// read by the map reader's PGM parser (so its size is checked against the map
// limits before a pixel is stored); Python reads PNG through Pillow and hands
// the values to costmap_travel_costs, so both read a value alike.
#include <cstdint>
#include <string>
#include <vector>

#include "mmp/ros_map.hpp"

namespace mmp {

inline constexpr int kCostmapFree = 0;
inline constexpr int kCostmapMaxNonLethal = 252;
inline constexpr int kCostmapInscribed = 253;
inline constexpr int kCostmapLethal = 254;
inline constexpr int kCostmapUnknown = 255;

struct CostmapValues {
  std::int32_t width = 0;
  std::int32_t height = 0;
  std::vector<std::uint8_t> values;  // row-major [y][x]
};

// The values of an 8-bit PGM costmap file. InputError, one line naming the
// file, for a file that cannot be read, is over kMaxFileBytes, is no PGM (a
// PNG: "use `mmp plan`"), or whose maxval is not 255 (a costmap is 8-bit).
CostmapValues read_costmap_pgm(const std::string& path);

// InputError naming `source` unless the costmap is `width` x `height` (the map's size).
void check_costmap_size(const CostmapValues& costmap, std::int32_t width, std::int32_t height,
                        const std::string& source);

// The travel cost of one value 0..255 (the rule above; +inf blocks).
// InputError for another value or a cost_travel_multiplier that
// check_cost_travel_multiplier (inflation.hpp) refuses.
float costmap_travel_cost(int value, double cost_travel_multiplier, UnknownRule unknown);

// What a value means to Nav2: "free", "inflated" (1..252), "inscribed", "lethal", "unknown".
const char* costmap_value_meaning(int value);

// Every value's travel cost, [y][x] row-major (float32, as CellCosts takes them).
std::vector<float> costmap_travel_costs(const CostmapValues& costmap, double cost_travel_multiplier,
                                        UnknownRule unknown);

}  // namespace mmp
