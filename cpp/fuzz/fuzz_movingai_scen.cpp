// libFuzzer harness: the MovingAI .scen loader (parse_movingai_scen) and the
// command-line point parser (parse_points), which reads similar tokens.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "mmp/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const mmp::ScenarioFile f = mmp::parse_movingai_scen(text, "fuzz.scen");
    for (const auto& q : f.queries) {
      MMP_FUZZ_CHECK(std::isfinite(q.optimal_length) && q.optimal_length >= 0);
    }
  } catch (const mmp::InputError&) {
  }
  try {
    const auto pts = mmp::parse_points(text, "waypoint");
    for (const auto& p : pts) {
      MMP_FUZZ_CHECK(std::abs(static_cast<std::int64_t>(p.x())) <= mmp::limits::kMaxCoordinate);
      MMP_FUZZ_CHECK(std::abs(static_cast<std::int64_t>(p.y())) <= mmp::limits::kMaxCoordinate);
    }
  } catch (const mmp::InputError&) {
  }
  return 0;
}
