#pragma once
// The grid search's moves (the reference implementation's neighbour order)
// and the distance metrics over integer move offsets (search.cpp,
// search_run.cpp).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>

// The search loop's helpers are cut out of it along its seams and must
// compile back into one loop: a call left in the hot loop would spill the
// loop's state that the compiler keeps in registers.
#if defined(__GNUC__) || defined(__clang__)
#define MMP_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define MMP_ALWAYS_INLINE inline
#endif

namespace mmp::search_detail {

inline constexpr double kSqrt2 = 1.4142135623730951;  // == std::sqrt(2.0), == Python's math.hypot(1, 1)

// Distance metrics over integer offsets. dx*dx + dy*dy is exact in double for
// any map we accept, so sqrt gives the correctly rounded Euclidean distance
// (the same value as Python's math.hypot on these inputs).
struct Euclidean {
  static double dist(std::int64_t dx, std::int64_t dy) { return std::sqrt(static_cast<double>(dx * dx + dy * dy)); }
};
struct Octile {
  static double dist(std::int64_t dx, std::int64_t dy) {
    const double a = static_cast<double>(std::llabs(dx)), b = static_cast<double>(std::llabs(dy));
    return std::max(a, b) + (kSqrt2 - 1.0) * std::min(a, b);
  }
};
struct Manhattan {
  static double dist(std::int64_t dx, std::int64_t dy) { return static_cast<double>(std::llabs(dx) + std::llabs(dy)); }
};

// Neighbour order of the reference implementation.
inline constexpr int kDx[8] = {-1, -1, 0, 1, 1, 1, 0, -1};
inline constexpr int kDy[8] = {0, 1, 1, 1, 0, -1, -1, -1};
inline constexpr int kCardinal[4] = {0, 2, 4, 6};
inline constexpr int kAllMoves[8] = {0, 1, 2, 3, 4, 5, 6, 7};

}  // namespace mmp::search_detail
