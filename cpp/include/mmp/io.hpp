#pragma once
// Map and query loaders, one header for them all. Every loader validates
// what it reads and throws InputError with one line naming the input and
// what is wrong.
//
// Formats (docs/design.md section 4):
//  - LLM-A* environment list: [{id, range_x, range_y, horizontal_barriers,
//    vertical_barriers, start_goal: [[start, goal, ...], ...]}, ...]; an
//    element may give one query as a query file does (start, goal): a list
//    of query objects is a list of maps, each with its query.
//  - MMP-A* query file: {range_x, range_y, horizontal_barriers,
//    vertical_barriers, start, goal, size?}; our scene format adds
//    irregular_obstacles: [{type: polygon, vertices: [[x, y], ...]},
//    {type: circle, center: [x, y], radius: r}, {type: mask, cells: [[x, y], ...]}]
//    (both: dataset_json.hpp)
//  - MovingAI .map and .scen (its lengths assume Diagonal::NoCornerCut; movingai.hpp).
//  - ROS map_server YAML + PGM (ros_map.hpp), with a world frame.
// Barrier formats: W = range_x[1], H = range_y[1], border cells blocked.
//
//  scene.hpp         Query, Scene: what every loader returns
//  dataset_json.hpp  the JSON formats
//  movingai.hpp      .map and .scen
//  map_files.hpp     read_file, load_maps (by extension), format_diagonal
//  query_points.hpp  parse_point(s), locate_query (the command-line flags)
#include "mmp/dataset_json.hpp"
#include "mmp/map_files.hpp"
#include "mmp/movingai.hpp"
#include "mmp/query_points.hpp"
#include "mmp/ros_map.hpp"
#include "mmp/scene.hpp"
