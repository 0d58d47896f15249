#pragma once
// The paper's JSON maps (io.hpp lists the formats): the LLM-A* environment
// list and the MMP-A* query and scene files. Barrier formats: W = range_x[1],
// H = range_y[1], border cells blocked. `source` names the input in error
// messages (InputError, one line); Compat::LlmAstar leaves zero-length
// barriers off the grid (compat.hpp, rule 1).
#include <string>
#include <vector>

#include "mmp/compat.hpp"
#include "mmp/scene.hpp"

namespace mmp {

std::vector<Scene> parse_llm_astar_environments(const std::string& text, const std::string& source,
                                                Compat compat = Compat::Off);
Scene parse_query_json(const std::string& text, const std::string& source, Compat compat = Compat::Off);

// Any JSON map: a list -> environment list; an object -> query/scene file.
std::vector<Scene> parse_json_maps(const std::string& text, const std::string& source, Compat compat = Compat::Off);

}  // namespace mmp
