#include "mmp/ros_map.hpp"

#include <cmath>

#include "mmp/errors.hpp"
#include "mmp/io.hpp"
#include "mmp/message_text.hpp"
#include "mmp/pgm.hpp"

namespace mmp {

UnknownRule parse_unknown_rule(const std::string& name) {
  if (name == "blocked") return UnknownRule::Blocked;
  if (name == "free") return UnknownRule::Free;
  throw InputError("unknown cells rule '" + name + "' is not one of blocked, free");
}

const char* to_string(UnknownRule rule) { return rule == UnknownRule::Free ? "free" : "blocked"; }

namespace {

[[noreturn]] void fail(const std::string& source, const std::string& what) { throw InputError(source + ": " + what); }

}  // namespace

void check_world_extent(const RosMapInfo& info, std::int64_t width, std::int64_t height, const std::string& source) {
  // Every cell centre and the map's far corner must be finite metres, or a
  // world path prints inf.
  const double ox = info.origin ? info.origin->x() : 0.0, oy = info.origin ? info.origin->y() : 0.0;
  const double w = static_cast<double>(width) * info.resolution, h = static_cast<double>(height) * info.resolution;
  if (!(std::isfinite(w) && std::isfinite(h) && std::isfinite(ox + w) && std::isfinite(oy + h))) {
    fail(source, "the map's world extent is not finite (origin + " + std::to_string(width) + " x " +
                     std::to_string(height) + " cells of resolution " + text::format_g(info.resolution) +
                     " m overflows a double)");
  }
}

RosCell classify_ros_pixel(double gray, const RosMapInfo& info) {
  if (info.mode == RosMode::Raw) {
    if (gray == 100) return RosCell::Occupied;
    return gray == 0 ? RosCell::Free : RosCell::Unknown;
  }
  const double p = info.negate ? gray / 255.0 : (255.0 - gray) / 255.0;
  if (p > info.occupied_thresh) return RosCell::Occupied;
  return p < info.free_thresh ? RosCell::Free : RosCell::Unknown;
}

std::string ros_image_path(const std::string& yaml_path, const std::string& image) {
  // os.path.dirname: everything up to the last '/', trailing '/'s removed unless all are '/'.
  const std::size_t slash = yaml_path.rfind('/');
  std::string head = slash == std::string::npos ? std::string() : yaml_path.substr(0, slash + 1);
  if (head.find_first_not_of('/') != std::string::npos) {
    while (!head.empty() && head.back() == '/') head.pop_back();
  }
  // os.path.join(head, image)
  if (!image.empty() && image.front() == '/') return image;
  if (head.empty() || head.back() == '/') return head + image;
  return head + "/" + image;
}

Scene load_ros_map(const std::string& yaml_path, UnknownRule unknown) {
  const RosMapInfo info = read_ros_map_yaml(yaml_path);
  const std::string image_path = ros_image_path(yaml_path, info.image);
  const GrayImage img = read_pgm(image_path);
  check_world_extent(info, img.width, img.height, yaml_path);
  Scene scene;
  scene.grid = Grid(img.width, img.height);
  scene.unknown_mask.assign(static_cast<std::size_t>(img.width) * img.height, 0);
  for (std::int32_t y = 0; y < img.height; ++y) {
    for (std::int32_t x = 0; x < img.width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * img.width + x;
      const RosCell c = classify_ros_pixel(img.gray(i), info);
      const bool blocked = unknown == UnknownRule::Blocked ? c != RosCell::Free : c == RosCell::Occupied;
      if (blocked) scene.grid.set_blocked(x, y);
      scene.unknown_mask[i] = c == RosCell::Unknown ? 1 : 0;
    }
  }
  const std::size_t slash = yaml_path.rfind('/');
  scene.name = slash == std::string::npos ? yaml_path : yaml_path.substr(slash + 1);
  scene.format = "ros";
  if (info.origin && info.has_resolution) {  // map_server needs both to place the map
    MapFrame frame;
    frame.resolution = info.resolution;
    frame.origin = info.origin->head<2>();
    frame.width = img.width;
    frame.height = img.height;
    scene.frame = frame;
  }
  return scene;
}

}  // namespace mmp
