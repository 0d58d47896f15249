// libFuzzer harness: the .npy travel-cost reader (parse_npy_costs). Bytes:
// the map's width and height (1..16 each), then the file. A file it accepts
// gives exactly W x H costs, each >= 1 or +inf, and its header's shape is the map's.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "mmp/errors.hpp"
#include "mmp/npy_costs.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const std::int32_t w = 1 + data[0] % 16, h = 1 + data[1] % 16;
  const std::string bytes(reinterpret_cast<const char*>(data) + 2, size - 2);
  try {
    const std::vector<float> costs = mmp::parse_npy_costs(bytes, "fuzz.npy", w, h);
    MMP_FUZZ_CHECK(costs.size() == static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
    for (float c : costs) MMP_FUZZ_CHECK(c >= 1.0f);  // false for NaN
  } catch (const mmp::InputError&) {
  }
  return 0;
}
