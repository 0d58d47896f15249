#pragma once
// Block labels and the corridor they define (docs/design.md section 5.8): a
// label per cell naming the block it belongs to, and the set of labels one
// query's search may enter. Built by the block abstraction
// (mmp/block_abstraction.hpp) or given by the caller; read by the search
// (mmp/search.hpp SearchOptions::corridor).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace mmp {

// Per-cell block labels of one map: label >= 0 is the block a cell belongs
// to, a negative label is no block (such a cell is never in a corridor).
// Built once per map and shared by every query on it (immutable; share it
// across threads freely). Kept in the grid's padded layout, the frame -1.
class BlockLabels {
 public:
  // `labels`: width * height values, row y at labels[y * row_stride] (x
  // along the row). Throws InputError for a size outside the grid limits or
  // a label >= limits::kMaxCells (the bitset over label ids would be huge).
  BlockLabels(std::int64_t width, std::int64_t height, const std::int32_t* labels, std::int64_t row_stride);
  // Labels already in the padded layout (the frame and every cell in no block
  // -1, every label < label_count <= limits::kMaxCells), taken without a copy:
  // the block abstraction's own (mmp/block_abstraction.hpp). Throws
  // InputError if `padded` is not (width + 2) * (height + 2) values.
  static std::shared_ptr<const BlockLabels> from_padded(std::int32_t width, std::int32_t height,
                                                        std::vector<std::int32_t>&& padded, std::int32_t label_count);
  std::int32_t width() const { return width_; }
  std::int32_t height() const { return height_; }
  std::int32_t label_count() const { return label_count_; }  // the largest label + 1 (0: no cell has one)
  std::int32_t at(std::int32_t x, std::int32_t y) const {
    return padded_[static_cast<std::size_t>(y + 1) * static_cast<std::size_t>(width_ + 2) + (x + 1)];
  }
  const std::int32_t* padded() const { return padded_.data(); }  // index as Grid::index
  std::size_t padded_size() const { return padded_.size(); }

 private:
  BlockLabels() = default;
  std::int32_t width_ = 0, height_ = 0, label_count_ = 0;
  std::vector<std::int32_t> padded_;
};

// The allowed cells of one query: those whose label l has allowed[l].
struct Corridor {
  std::shared_ptr<const BlockLabels> labels;
  std::vector<bool> allowed;  // one bit per label id, allowed.size() == labels->label_count()
};

// A corridor over `labels` allowing the given label ids (duplicates are
// fine). Throws InputError for no labels or an id outside [0, label_count).
Corridor make_corridor(std::shared_ptr<const BlockLabels> labels, const std::vector<std::int64_t>& allowed_labels);

}  // namespace mmp
