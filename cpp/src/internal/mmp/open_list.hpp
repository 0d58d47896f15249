#pragma once
// The search's OPEN list: entries packed as 128-bit keys in the core's
// std::priority_queue (search_run.cpp).
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <queue>
#include <vector>

namespace mmp::search_detail {

// OPEN entries: (f, tie, cell) in 16 bytes, compared as unsigned integers: a non-negative
// double's bit pattern orders like its value (f and g are never negative,
// never -0.0, never NaN).
//  - reference mode: tie = order = x * H + y, so f ties go to smaller x,
//    then smaller y (docs/design.md section 5);
//  - prefer_larger_g: tie = ~float(g) bits, so f ties go to the
//    larger g, compared in single precision (rounding is monotone, so a
//    larger g never loses; g values within float precision of each other
//    tie), then to the smaller padded index (smaller y, then smaller x).
//    A 64-bit g would make the entry 24 bytes and its three-part compare
//    branchy; this is a tie-breaking rule beyond reference mode, which needs
//    no particular order among equal keys.
inline std::uint64_t key_bits(double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  return bits;
}
inline std::uint32_t deeper_first(double g) {
  const float gf = static_cast<float>(g);
  std::uint32_t bits;
  std::memcpy(&bits, &gf, sizeof bits);
  return ~bits;
}

#if defined(__SIZEOF_INT128__)
// Each entry is one 128-bit integer, f << 64 | tie << 32 | cell. As a
// scalar, GCC compiles the heap's choice between two children to conditional
// moves (a branch there mispredicts about half the time) and keeps entries
// in registers; as a struct it branched, and spilled and reloaded the moved
// entry through a store-forwarding stall on every pop. The price: on heaps
// far larger than the caches, a branch let the CPU run ahead into the next
// level; measured in docs/benchmarks.md.
__extension__ using Key128 = unsigned __int128;
inline Key128 pack(std::uint64_t f, std::uint32_t tie, std::uint32_t cell) {
  return Key128{f} << 64 | Key128{tie} << 32 | cell;
}
inline std::uint32_t key_tie(Key128 k) { return static_cast<std::uint32_t>(k >> 32); }
inline std::uint32_t key_cell(Key128 k) { return static_cast<std::uint32_t>(k); }
inline bool key_before(Key128 a, Key128 b) { return a < b; }
#else
struct Key128 {
  std::uint64_t f;
  std::uint64_t tie_cell;  // tie << 32 | cell
};
inline Key128 pack(std::uint64_t f, std::uint32_t tie, std::uint32_t cell) {
  return Key128{f, std::uint64_t{tie} << 32 | cell};
}
inline std::uint32_t key_tie(Key128 k) { return static_cast<std::uint32_t>(k.tie_cell >> 32); }
inline std::uint32_t key_cell(Key128 k) { return static_cast<std::uint32_t>(k.tie_cell); }
inline bool key_before(Key128 a, Key128 b) { return (a.f < b.f) | ((a.f == b.f) & (a.tie_cell < b.tie_cell)); }
#endif
// One entry type for both rules: tie = order (reference) or deeper_first(g).
using Entry = Key128;

// The core's std::priority_queue (the design's choice, docs/design.md section 2), with access to its container for
// re-keying every entry in O(n) when the target switches. `key_before` is a total
// order on distinct cells, and equal keys can only be two entries of one
// cell, which are interchangeable, so the pop sequence is that of any exact
// priority queue (the reference's heapq included) and of eager re-keying.
template <class E>
struct Later {
  bool operator()(const E& a, const E& b) const { return key_before(b, a); }
};

template <class E>
class OpenList : public std::priority_queue<E, std::vector<E>, Later<E>> {
 public:
  std::vector<E>& entries() { return this->c; }
  void reheap() { std::make_heap(this->c.begin(), this->c.end(), this->comp); }
};

}  // namespace mmp::search_detail
