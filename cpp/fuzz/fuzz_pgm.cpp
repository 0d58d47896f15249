// libFuzzer harness: the PGM reader (parse_pgm, P2 and P5). An image it
// accepts has a size within the limits and exactly one value per pixel, each
// within its depth's scale.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.hpp"
#include "mmp/errors.hpp"
#include "mmp/pgm.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    const mmp::GrayImage img = mmp::parse_pgm(bytes, "fuzz.pgm");
    MMP_FUZZ_CHECK(img.width > 0 && img.height > 0);
    MMP_FUZZ_CHECK(img.width <= mmp::limits::kMaxSide && img.height <= mmp::limits::kMaxSide);
    MMP_FUZZ_CHECK(std::int64_t{img.width} * img.height <= mmp::limits::kMaxCells);
    MMP_FUZZ_CHECK(img.values.size() == static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height));
    for (std::size_t i = 0; i < img.values.size(); ++i) {
      MMP_FUZZ_CHECK(img.deep || img.values[i] <= 255);
      MMP_FUZZ_CHECK(img.gray(i) >= 0 && img.gray(i) <= 255);
    }
  } catch (const mmp::InputError&) {
  }
  return 0;
}
