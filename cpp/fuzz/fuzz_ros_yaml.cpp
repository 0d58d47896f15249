// libFuzzer harness: the ROS map YAML reader (yaml-cpp under the depth and
// node caps, then the map_server keys: parse_ros_map_yaml). Whatever it
// accepts must be a map the loader can use: thresholds ordered within
// [0, 1], a finite resolution > 0, a finite origin with yaw 0, a non-empty
// image name without NUL no longer than the text; whatever it refuses, it
// refuses with an InputError (a yaml-cpp exception escaping is a crash).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "mmp/errors.hpp"
#include "mmp/map_frame.hpp"
#include "mmp/ros_map.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const mmp::RosMapInfo info = mmp::parse_ros_map_yaml(text, "fuzz.yaml");
    MMP_FUZZ_CHECK(0 <= info.free_thresh && info.free_thresh <= info.occupied_thresh && info.occupied_thresh <= 1);
    MMP_FUZZ_CHECK(std::isfinite(info.resolution) && info.resolution > 0);
    if (info.origin) {
      MMP_FUZZ_CHECK(std::isfinite(info.origin->x()) && std::isfinite(info.origin->y()));
      MMP_FUZZ_CHECK(info.origin->z() == 0);
    }
    MMP_FUZZ_CHECK(!(info.negate && info.mode == mmp::RosMode::Raw));
    MMP_FUZZ_CHECK(info.image.find('\0') == std::string::npos);  // the system would open the name cut there
    MMP_FUZZ_CHECK(!info.image.empty());
    // yaml-cpp's escapes (\U0010FFFF in 10 bytes gives 4) never make a name longer than the text
    MMP_FUZZ_CHECK(info.image.size() <= text.size());
    try {  // a world extent past the doubles is refused, else every corner is finite
      mmp::check_world_extent(info, 65536, 65536, "fuzz.yaml");
      MMP_FUZZ_CHECK(std::isfinite(65536 * info.resolution));
    } catch (const mmp::InputError&) {
    }
    for (double g = 0; g <= 255; g += 0.5) (void)mmp::classify_ros_pixel(g, info);
    if (info.origin) {  // the exact world -> cell rule on the file's origin and resolution
      mmp::MapFrame frame;
      frame.resolution = info.resolution;
      frame.origin = info.origin->head<2>();
      frame.width = frame.height = 1024;
      for (const double k : {0.0, 0.5, 1.0, 3.0, 1023.0, 1024.0, -1.0}) {
        try {
          const mmp::Cell c = frame.to_cell(frame.origin + Eigen::Vector2d(k, k) * frame.resolution, "fuzz");
          MMP_FUZZ_CHECK(c.x() >= 0 && c.x() < 1024 && c.y() >= 0 && c.y() < 1024);
        } catch (const mmp::InputError&) {
        }
      }
    }
  } catch (const mmp::InputError&) {
  }
  return 0;
}
