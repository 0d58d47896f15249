// The method mmp-astar's defaults (docs/design.md section 5.7): the paper's alpha = 0.7
// (MMP-A* paper, Sec. 4.1) and its per-switch decay alpha^k (Algorithm 1). mmp_plan reads
// them here and the Python layer through the binding (_core.MMP_ASTAR_ALPHA, MMP_ASTAR_DECAY),
// so the one default is spelled once. The core's SearchOptions keep alpha 1 (LLM-A*).
#pragma once

#include <cstdint>

#include "mmp/search.hpp"

namespace mmp {

inline constexpr double kMmpAstarAlpha = 0.7;
inline constexpr Decay kMmpAstarDecay = Decay::PerSwitch;

// The block corridor's defaults (design.md section 5.8), measured (docs/benchmarks.md,
// "Corridor block side"): the coarse route's own nodes (ring 0) of an abstraction in
// 3 x 3 blocks. mmp_plan --corridor and the Python layer (_core.CORRIDOR_RING,
// CORRIDOR_BLOCK: guidance/planner.py) read them here.
inline constexpr std::int64_t kCorridorRing = 0;
inline constexpr std::int64_t kCorridorBlock = 3;

}  // namespace mmp
