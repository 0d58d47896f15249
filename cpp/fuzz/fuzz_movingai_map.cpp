// libFuzzer harness: the MovingAI .map loader (parse_movingai_map).
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "mmp/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const mmp::Scene s = mmp::parse_movingai_map(text, "fuzz.map");
    mmp_fuzz::check_scene(s);
  } catch (const mmp::InputError&) {
  }
  return 0;
}
