// libFuzzer harness: the LLM-A* environment-list loader
// (parse_llm_astar_environments). Only mmp::InputError may escape.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "mmp/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto scenes = mmp::parse_llm_astar_environments(text, "fuzz_env.json");
    for (const auto& s : scenes) mmp_fuzz::check_scene(s);
  } catch (const mmp::InputError&) {
  }
  return 0;
}
