#include "mmp/costmap_file.hpp"

#include <cmath>
#include <limits>

#include "mmp/errors.hpp"
#include "mmp/inflation.hpp"
#include "mmp/io.hpp"
#include "mmp/limits.hpp"
#include "mmp/pgm.hpp"

namespace mmp {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

}  // namespace

CostmapValues read_costmap_pgm(const std::string& path) {
  const std::string bytes = read_file(path, limits::kMaxFileBytes);
  const GrayImage img = parse_pgm(bytes, path);
  if (img.maxval != 255) {  // another maxval is rescaled to 0..255 or 0..65535: the values would change
    throw InputError(path + ": a costmap is an 8-bit image (PGM maxval 255, values 0..255), this one has maxval " +
                     std::to_string(img.maxval));
  }
  CostmapValues out;
  out.width = img.width;
  out.height = img.height;
  out.values.resize(img.values.size());
  for (std::size_t i = 0; i < img.values.size(); ++i) out.values[i] = static_cast<std::uint8_t>(img.values[i]);
  return out;
}

void check_costmap_size(const CostmapValues& c, std::int32_t width, std::int32_t height, const std::string& source) {
  if (c.width != width || c.height != height) {
    throw InputError(source + ": the costmap is " + std::to_string(c.width) + " x " + std::to_string(c.height) +
                     " cells, the map is " + std::to_string(width) + " x " + std::to_string(height));
  }
  if (c.values.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height)) {
    throw InputError(source + ": the costmap's values do not fill its " + std::to_string(width) + " x " +
                     std::to_string(height) + " cells");
  }
}

namespace {
inline float cost_of(int v, double m, UnknownRule unknown) {
  if (v == kCostmapUnknown) return unknown == UnknownRule::Free ? 1.0f : kInf;
  if (v >= kCostmapInscribed || v < 0) return kInf;
  return static_cast<float>(1.0 + m * static_cast<double>(v) / static_cast<double>(kCostmapMaxNonLethal));
}
}  // namespace

const char* costmap_value_meaning(int v) {
  if (v == kCostmapFree) return "free";
  if (v == kCostmapInscribed) return "inscribed";
  if (v == kCostmapLethal) return "lethal";
  if (v == kCostmapUnknown) return "unknown";
  return v > kCostmapFree && v <= kCostmapMaxNonLethal ? "inflated" : "not a costmap value";
}

float costmap_travel_cost(int value, double m, UnknownRule unknown) {
  check_cost_travel_multiplier(m);
  if (value < 0 || value > 255) throw InputError("costmap value " + std::to_string(value) + " is not in 0..255");
  return cost_of(value, m, unknown);
}

std::vector<float> costmap_travel_costs(const CostmapValues& c, double m, UnknownRule unknown) {
  check_cost_travel_multiplier(m);
  float table[256];  // one cost per value, looked up per cell
  for (int v = 0; v < 256; ++v) table[v] = cost_of(v, m, unknown);
  std::vector<float> out(c.values.size());
  for (std::size_t i = 0; i < c.values.size(); ++i) out[i] = table[c.values[i]];
  return out;
}

}  // namespace mmp
