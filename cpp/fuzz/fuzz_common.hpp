#pragma once
// Shared checks for the libFuzzer harnesses: every loaded scene must be
// internally consistent (sizes within the limits, obstacle cells inside the
// map and blocked, skeletons inside the map). A violated check aborts, which
// libFuzzer reports as a crash.
#include <cstdio>
#include <cstdlib>

#include "mmp/io.hpp"
#include "mmp/limits.hpp"

namespace mmp_fuzz {

#define MMP_FUZZ_CHECK(cond)                                                        \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      std::fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                 \
    }                                                                               \
  } while (0)

inline void check_barrier_inside(const mmp::Grid& g, const mmp::Barrier& b, bool horizontal) {
  const std::int32_t line_max = horizontal ? g.height() : g.width();
  const std::int32_t along_max = horizontal ? g.width() : g.height();
  MMP_FUZZ_CHECK(b.line >= 0 && b.line < line_max);
  MMP_FUZZ_CHECK(b.from >= 0 && b.from <= b.to && b.to < along_max);
}

inline void check_scene(const mmp::Scene& s) {
  const mmp::Grid& g = s.grid;
  MMP_FUZZ_CHECK(g.width() > 0 && g.height() > 0);
  MMP_FUZZ_CHECK(g.width() <= mmp::limits::kMaxSide && g.height() <= mmp::limits::kMaxSide);
  MMP_FUZZ_CHECK(g.cell_count() <= mmp::limits::kMaxCells);
  MMP_FUZZ_CHECK(g.padded_size() == static_cast<std::size_t>(g.width() + 2) * static_cast<std::size_t>(g.height() + 2));
  MMP_FUZZ_CHECK(g.to_mask().size() == static_cast<std::size_t>(g.cell_count()));
  MMP_FUZZ_CHECK(static_cast<std::int64_t>(s.irregular.size()) <= mmp::limits::kMaxObstacles);
  for (const auto& ob : s.irregular) {
    MMP_FUZZ_CHECK(!ob.cells.empty());
    for (const auto& c : ob.cells) {
      MMP_FUZZ_CHECK(g.in_bounds(c));
      MMP_FUZZ_CHECK(g.blocked(c));
    }
    check_barrier_inside(g, ob.skeleton_horizontal, true);
    check_barrier_inside(g, ob.skeleton_vertical, false);
  }
}

}  // namespace mmp_fuzz
