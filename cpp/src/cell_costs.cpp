#include "mmp/cell_costs.hpp"

#include <cmath>
#include <string>

#include "mmp/errors.hpp"
#include "mmp/grid.hpp"
#include "mmp/message_text.hpp"

namespace mmp {

std::shared_ptr<const CellCosts> CellCosts::for_grid(const Grid& grid, const float* data, std::int64_t row_stride) {
  const std::int32_t w = grid.width(), h = grid.height();
  if (grid.cell_count() == 0) throw InputError("costs: the map is empty");
  if (data == nullptr || row_stride < w) throw InputError("costs: no cost data");
  std::shared_ptr<CellCosts> out(new CellCosts());
  out->width_ = w;
  out->height_ = h;
  out->padded_.assign(static_cast<std::size_t>(grid.padded_size()), kInf);
  float least = kInf;
  for (std::int32_t y = 0; y < h; ++y) {
    const float* row = data + y * row_stride;
    float* dst = out->padded_.data() + grid.index(0, y);
    for (std::int32_t x = 0; x < w; ++x) {
      const float c = row[x];
      const bool ok = c >= 1.0f;  // false for NaN and -inf
      if (!ok && !grid.blocked(x, y)) {
        throw InputError("costs: cell (" + std::to_string(x) + ", " + std::to_string(y) + ") costs " +
                         (std::isnan(c) ? std::string("NaN") : text::format_value(c)) +
                         ": a free cell costs a number >= 1 (inf blocks it)");
      }
      dst[x] = ok ? c : kInf;
      if (ok && c < least) least = c;
    }
  }
  out->least_ = least < kInf ? static_cast<double>(least) : 1.0;
  return out;
}

}  // namespace mmp
