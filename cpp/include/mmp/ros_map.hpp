#pragma once
// ROS map_server maps: a YAML file naming an image, read as map_server
// reads them and checked as the loader checks them (docs/design.md section
// 4); `mmp plan` (python/mmp_astar/maps.py) and mmp_plan both read the YAML
// here, and PGM images through pgm.hpp:
//  - the YAML is parsed by yaml-cpp, as map_server parses it (comments,
//    quoting, flow or block lists are YAML's), after the file-size cap
//    (limits::kMaxYamlBytes) and under the depth and node caps
//    (kMaxYamlDepth, kMaxYamlNodes); a file that is not UTF-8, not valid
//    YAML, not a mapping at the top, or names a key twice is refused;
//  - `image` (required, a non-empty name relative to the YAML's folder, no
//    NUL), `resolution` (> 0, default 1), `origin` [x, y, yaw] (a list of
//    three finite numbers; yaw must be 0), `negate` (0 or 1, or a YAML
//    boolean), `occupied_thresh` (0.65), `free_thresh` (0.196), with
//    0 <= free <= occupied <= 1, `mode` (trinary, scale, raw; any case);
//    numbers as yaml-cpp converts them (C-locale decimals, .inf, .nan);
//    negate with raw is refused (ROS 1 and Nav2 read it differently); other
//    keys are ignored; the checks run in this order: image, thresholds,
//    negate, their range, mode, resolution, origin;
//  - trinary and scale: p = (255 - gray) / 255 (gray / 255 with negate);
//    occupied when p > occupied_thresh, free when p < free_thresh, else
//    unknown (scale's graded cells are unknown: the grid has no costs);
//    raw: gray 0 free, 100 occupied, anything else unknown;
//  - occupied cells are blocked; unknown cells too unless UnknownRule::Free;
//  - a map whose world extent, origin + size x resolution, is not finite is
//    refused;
//  - with both `resolution` and `origin` the scene has a world frame
//    (map_frame.hpp).
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>

namespace mmp {

struct Scene;  // io.hpp

enum class UnknownRule { Blocked, Free };
UnknownRule parse_unknown_rule(const std::string& name);  // "blocked" | "free"; throws InputError
const char* to_string(UnknownRule rule);

enum class RosMode { Trinary, Scale, Raw };

struct RosMapInfo {
  std::string image;  // as the YAML names it
  double resolution = 1.0;
  bool has_resolution = false;
  std::optional<Eigen::Vector3d> origin;  // x, y, yaw (yaw 0)
  bool negate = false;
  double occupied_thresh = 0.65;
  double free_thresh = 0.196;
  RosMode mode = RosMode::Trinary;
};

// The YAML's keys, checked; `source` names the file in errors (InputError,
// one line naming the file and the key). ros_map_yaml.cpp.
RosMapInfo parse_ros_map_yaml(const std::string& text, const std::string& source);
// The same from the file at `path`, its size checked before it is read.
RosMapInfo read_ros_map_yaml(const std::string& path);

enum class RosCell : std::uint8_t { Free = 0, Occupied = 1, Unknown = 2 };
// One pixel of gray level `gray` (0..255 scale, pgm.hpp's GrayImage::gray).
RosCell classify_ros_pixel(double gray, const RosMapInfo& info);

// InputError unless the map's far corner, origin + (W, H) x resolution
// (origin 0 when absent), is finite metres: every cell centre is then finite.
void check_world_extent(const RosMapInfo& info, std::int64_t width, std::int64_t height, const std::string& source);

// The image path as Python's os.path.join(os.path.dirname(yaml), image) gives it.
std::string ros_image_path(const std::string& yaml_path, const std::string& image);

// YAML + image from files: one scene, format "ros", named after the YAML file.
Scene load_ros_map(const std::string& yaml_path, UnknownRule unknown = UnknownRule::Blocked);

}  // namespace mmp
