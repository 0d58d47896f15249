#pragma once
// Map files: reading one (bounded, regular files only) and loading it by
// its extension with the loader of its format (io.hpp lists them).
#include <cstdint>
#include <string>
#include <vector>

#include "mmp/compat.hpp"
#include "mmp/limits.hpp"
#include "mmp/ros_map.hpp"
#include "mmp/scene.hpp"
#include "mmp/search.hpp"

namespace mmp {

// The move rule a map format assumes (maps.py `format_diagonal`): no-corner-cut
// for MovingAI (the rule of its optimal lengths) and for robot maps (ROS
// "ros", images "image": a robot does not squeeze between two blocked cells
// touching at a corner); always for the paper's JSON formats (their counts).
Diagonal format_diagonal(const std::string& format);

// Reads a whole file of at most `max_bytes` (checked on its size before
// reading), throwing InputError if it can't; only a regular file is read (a
// FIFO would block, a folder is no map), and a name holding a NUL byte is
// refused (the system would read the name cut there).
std::string read_file(const std::string& path, std::int64_t max_bytes = limits::kMaxFileBytes);

// Loads by extension: .json, .map, .scen (the map named inside it, looked up
// beside the .scen), .yaml/.yml (a ROS map: ros_map.hpp; `unknown` says what
// its unknown cells are). Returns one scene per map in the file.
std::vector<Scene> load_maps(const std::string& path, Compat compat = Compat::Off,
                             UnknownRule unknown = UnknownRule::Blocked);

}  // namespace mmp
