#pragma once
// PGM images (P2 plain, P5 binary; maxval 1..65535), the images of ROS maps
// for mmp_plan and `mmp plan` alike (python/mmp_astar/images.py hands PGM to
// this reader), decoded as Pillow's PpmImagePlugin decodes them, so that a
// PGM given as a plain image map (Pillow) has the same gray levels
// (docs/design.md section 4):
//  - header: the magic "P2" or "P5" ended by whitespace, then width, height
//    and maxval as tokens of at most 10 bytes (Python integers: a sign and
//    single '_' between digits allowed), separated by whitespace; a '#'
//    comment runs to the next \r or \n and joins the text on either side of
//    it; the data starts after the one whitespace byte ending maxval;
//  - P5, maxval 255 or 65535: the bytes as they are (16-bit big-endian);
//    other maxvals: round(v / maxval * M) (half to even), at most M, with M =
//    255 for maxval <= 255 and 65535 above; too few bytes are an error, more
//    are ignored;
//  - P2: whitespace-separated decimal values <= maxval, scaled the same way;
//    '#' comments anywhere; tokens after the last pixel are not read, except
//    that a token of more than 10 bytes at the end of a 1 MiB block is an error
//    (Pillow reads in such blocks);
//  - width and height > 0, within limits::kMaxSide and limits::kMaxCells.
// Any other image (PNG, PPM, PBM, ...) is refused in one line: mmp_plan reads
// PGM only (no image library); `mmp plan` reads the others with Pillow.
#include <cstdint>
#include <string>
#include <vector>

namespace mmp {

struct GrayImage {
  std::int32_t width = 0;
  std::int32_t height = 0;
  std::int64_t maxval = 255;          // as the header declares it (the values are scaled, see above)
  bool deep = false;                  // maxval > 255: values on 0..65535 (Pillow's mode "I")
  std::vector<std::uint16_t> values;  // row-major, row 0 = the image's top row
  // The gray level on the 0..255 scale, as maps.py computes it (value / 257 for deep images).
  double gray(std::size_t i) const { return deep ? values[i] / 257.0 : static_cast<double>(values[i]); }
};

// Throws InputError "SOURCE: ..." in one line.
GrayImage parse_pgm(const std::string& bytes, const std::string& source);
// The file at `path` (io.hpp read_file: a regular file within limits::kMaxFileBytes).
GrayImage read_pgm(const std::string& path);

}  // namespace mmp
