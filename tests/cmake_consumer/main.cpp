// Plans one query on a hand-built grid through the installed (or
// add_subdirectory'd) mmp::core and checks the path: a wall at x = 2 with a
// gap at y = 3 forces the path (0,0) -> (4,0) through (2,3).
#include <cmath>
#include <cstdio>

#include "mmp/grid.hpp"
#include "mmp/search.hpp"

int main() {
  mmp::Grid grid(5, 4);
  for (int y = 0; y < 3; ++y) grid.set_blocked(2, y);
  const mmp::SearchResult r = mmp::search(grid, mmp::make_cell(0, 0), mmp::make_cell(4, 0));
  const double expected = 2.0 + 4.0 * std::sqrt(2.0);  // 2 straight steps, 4 diagonal
  std::printf("found=%d cells=%zu length=%.6f expected=%.6f\n", r.found, r.path.size(), r.length, expected);
  return r.found && r.path.size() == 7 && std::abs(r.length - expected) < 1e-9 ? 0 : 1;
}
