#pragma once
// MovingAI benchmark maps (.map) and scenarios (.scen); a scenario's optimal
// lengths assume Diagonal::NoCornerCut. `source` names the input in error
// messages (InputError, one line).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "mmp/scene.hpp"

namespace mmp {

Scene parse_movingai_map(const std::string& text, const std::string& source);

struct ScenarioFile {
  std::string map_name;      // as written in the .scen (every entry names this map, by base name)
  std::size_t map_line = 0;  // the line of the first entry
  std::vector<Query> queries;
  std::int32_t map_width = 0, map_height = 0;
};
ScenarioFile parse_movingai_scen(const std::string& text, const std::string& source);

}  // namespace mmp
