#include "mmp/block_labels.hpp"

#include <algorithm>
#include <string>
#include <utility>

#include "mmp/errors.hpp"
#include "mmp/limits.hpp"

namespace mmp {

BlockLabels::BlockLabels(std::int64_t width, std::int64_t height, const std::int32_t* labels, std::int64_t row_stride) {
  const std::string size = std::to_string(width) + " x " + std::to_string(height);
  if (width <= 0 || height <= 0 || width > limits::kMaxSide || height > limits::kMaxSide ||
      width * height > limits::kMaxCells) {
    throw InputError("block labels " + size + " are not a map size (1.." + std::to_string(limits::kMaxSide) +
                     " per side, " + std::to_string(limits::kMaxCells) + " cells)");
  }
  if (labels == nullptr || row_stride < width) throw InputError("block labels " + size + ": no label data");
  width_ = static_cast<std::int32_t>(width);
  height_ = static_cast<std::int32_t>(height);
  const std::size_t stride = static_cast<std::size_t>(width) + 2;
  padded_.assign(stride * static_cast<std::size_t>(height + 2), -1);
  std::int32_t top = -1;
  for (std::int64_t y = 0; y < height; ++y) {
    const std::int32_t* row = labels + y * row_stride;
    std::int32_t* out = padded_.data() + static_cast<std::size_t>(y + 1) * stride + 1;
    for (std::int64_t x = 0; x < width; ++x) {
      const std::int32_t l = row[x];
      if (l >= limits::kMaxCells) {
        throw InputError("block label " + std::to_string(l) + " at (" + std::to_string(x) + ", " + std::to_string(y) +
                         ") is above the limit " + std::to_string(limits::kMaxCells - 1));
      }
      out[x] = l < 0 ? -1 : l;
      top = std::max(top, l);
    }
  }
  label_count_ = top + 1;
}

std::shared_ptr<const BlockLabels> BlockLabels::from_padded(std::int32_t width, std::int32_t height,
                                                            std::vector<std::int32_t>&& padded,
                                                            std::int32_t label_count) {
  if (width <= 0 || height <= 0 ||
      padded.size() != (static_cast<std::size_t>(width) + 2) * (static_cast<std::size_t>(height) + 2) ||
      label_count < 0 || label_count > limits::kMaxCells) {
    throw InputError("block labels: padded labels do not fit a " + std::to_string(width) + " x " +
                     std::to_string(height) + " map");
  }
  std::shared_ptr<BlockLabels> out(new BlockLabels());
  out->width_ = width;
  out->height_ = height;
  out->label_count_ = label_count;
  out->padded_ = std::move(padded);
  return out;
}

Corridor make_corridor(std::shared_ptr<const BlockLabels> labels, const std::vector<std::int64_t>& allowed_labels) {
  if (!labels) throw InputError("corridor: no block labels");
  Corridor c;
  c.allowed.assign(static_cast<std::size_t>(labels->label_count()), false);
  for (const std::int64_t l : allowed_labels) {
    if (l < 0 || l >= labels->label_count()) {
      throw InputError("corridor: allowed label " + std::to_string(l) + " is not a block label (0.." +
                       std::to_string(labels->label_count() - 1) + ")");
    }
    c.allowed[static_cast<std::size_t>(l)] = true;
  }
  c.labels = std::move(labels);
  return c;
}

}  // namespace mmp
