#pragma once
// A .npy file of float travel costs (docs/design.md section 14.3), read by a
// bounded reader of NumPy's format (numpy.lib.format, versions 1.0, 2.0 and
// 3.0) that accepts only what the costs need, so mmp_plan reads the file
// `np.save(path, costs)` writes without Python, and `mmp plan` reads it with
// the same code:
//  - the magic "\x93NUMPY", a version byte pair, the header's length (2 bytes
//    little-endian in 1.0, 4 in 2.0 and 3.0), at most kMaxNpyHeader bytes;
//  - the header, a Python dict literal of exactly the keys 'descr',
//    'fortran_order' and 'shape' in any order: descr '<f4' or '<f8' (also
//    '=' or '|' for the native little-endian order), fortran_order False,
//    shape a 2-tuple (H, W) of the map's size; strings without escapes;
//  - then H * W values, row-major; fewer bytes are an error, more are ignored
//    (as numpy.load);
//  - each a number >= 1 or +inf (blocks the cell); NaN, a value below 1 or
//    -inf, or a finite float64 beyond float32, is an InputError naming the
//    cell. The file is at most limits::kMaxFileBytes (read_file).
#include <cstdint>
#include <string>
#include <vector>

namespace mmp {

inline constexpr std::size_t kMaxNpyHeader = 65535;  // numpy writes 64..4096-byte headers

// The W x H costs [y][x] as float32 (CellCosts' type) from the file's bytes.
// InputError, one line naming `source`, for anything above it refuses.
std::vector<float> parse_npy_costs(const std::string& bytes, const std::string& source, std::int32_t width,
                                   std::int32_t height);
// The same from a file (read_file: a regular file of at most kMaxFileBytes).
std::vector<float> read_npy_costs(const std::string& path, std::int32_t width, std::int32_t height);

}  // namespace mmp
