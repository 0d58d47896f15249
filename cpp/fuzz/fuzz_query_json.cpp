// libFuzzer harness: the MMP-A* query / scene JSON loader (parse_query_json)
// and the format dispatcher (parse_json_maps). Bad input must raise
// mmp::InputError and nothing else; a loaded scene must be consistent.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "mmp/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const mmp::Scene s = mmp::parse_query_json(text, "fuzz.json");
    mmp_fuzz::check_scene(s);
  } catch (const mmp::InputError&) {
  }
  try {
    for (const auto& s : mmp::parse_json_maps(text, "fuzz.json")) mmp_fuzz::check_scene(s);
  } catch (const mmp::InputError&) {
  }
  return 0;
}
