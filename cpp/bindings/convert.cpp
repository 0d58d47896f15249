// The conversions of convert.hpp.
#include "convert.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>

namespace mmp_bindings {

namespace {

template <class T>
mmp::Grid grid_from_typed(const py::array& arr) {
  const auto view = arr.unchecked<T, 2>();
  mmp::Grid grid(view.shape(1), view.shape(0));
  for (py::ssize_t y = 0; y < view.shape(0); ++y) {
    for (py::ssize_t x = 0; x < view.shape(1); ++x) {
      if (view(y, x) != T(0)) grid.set_blocked(x, y);
    }
  }
  return grid;
}

}  // namespace

Cell to_cell(const Point& p, const char* what) {
  if (std::llabs(p.first) > 1000000000 || std::llabs(p.second) > 1000000000) {
    throw mmp::InputError(std::string(what) + " coordinates are out of range");
  }
  return Cell(static_cast<std::int32_t>(p.first), static_cast<std::int32_t>(p.second));
}

std::vector<Cell> to_cells(const std::vector<Point>& ps, const char* what) {
  std::vector<Cell> out;
  out.reserve(ps.size());
  for (const auto& p : ps) out.push_back(to_cell(p, what));
  return out;
}

py::list to_list(const std::vector<Cell>& cells) {
  py::list out;
  for (const Cell& c : cells) out.append(py::make_tuple(c.x(), c.y()));
  return out;
}

py::tuple to_tuple(const Cell& c) { return py::make_tuple(c.x(), c.y()); }

mmp::Grid grid_from_array(const py::array& arr) {
  if (arr.ndim() != 2) {
    throw mmp::InputError("occupancy must be a 2-D array indexed [y, x], got " + std::to_string(arr.ndim()) +
                          " dimensions");
  }
  const char kind = arr.dtype().kind();
  const auto size = arr.dtype().itemsize();
  // Fast path for one-byte masks with contiguous rows (the usual C-order bool
  // array): hand the buffer to Grid::from_mask, one pass with no per-cell
  // bounds checks (per-cell set_blocked took ~55 ms on a 4096^2 map).
  if ((kind == 'b' || (kind == 'u' && size == 1)) && arr.strides(1) == 1 && arr.strides(0) >= arr.shape(1)) {
    return mmp::Grid::from_mask(static_cast<const std::uint8_t*>(arr.data()), arr.shape(1), arr.shape(0),
                                arr.strides(0));
  }
  if (kind == 'b') return grid_from_typed<bool>(arr);
  if (kind == 'u' && size == 1) return grid_from_typed<std::uint8_t>(arr);
  if (kind == 'i' || kind == 'u') return grid_from_typed<std::int64_t>(arr.attr("astype")("int64"));
  if (kind == 'f') return grid_from_typed<double>(arr.attr("astype")("float64"));
  throw mmp::InputError(std::string("occupancy dtype must be bool, integer or float, got '") +
                        std::string(py::str(arr.dtype())) + "'");
}

std::shared_ptr<const mmp::CellCosts> costs_from_array(const mmp::Grid& grid, const py::object& obj) {
  if (!py::isinstance<py::array>(obj)) {
    throw mmp::InputError("costs must be a 2-D number array [y, x], got " +
                          std::string(py::str(py::type::of(obj).attr("__name__"))));
  }
  const auto arr = obj.cast<py::array>();
  const char kind = arr.dtype().kind();
  if (arr.ndim() != 2 || !(kind == 'f' || kind == 'i' || kind == 'u')) {
    throw mmp::InputError("costs must be a 2-D number array [y, x], got a " + std::to_string(arr.ndim()) + "-D " +
                          std::string(py::str(arr.dtype())) + " array");
  }
  if (arr.shape(0) != grid.height() || arr.shape(1) != grid.width()) {
    throw mmp::InputError("costs are " + std::to_string(arr.shape(1)) + " x " + std::to_string(arr.shape(0)) +
                          " (width x height), the map is " + std::to_string(grid.width()) + " x " +
                          std::to_string(grid.height()));
  }
  const auto wide = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(arr);
  const auto v = wide.unchecked<2>();
  std::vector<float> narrow(static_cast<std::size_t>(grid.cell_count()));
  for (py::ssize_t y = 0; y < v.shape(0); ++y) {
    for (py::ssize_t x = 0; x < v.shape(1); ++x) {
      const double c = v(y, x);
      const auto f = static_cast<float>(c);
      if (std::isfinite(c) && !std::isfinite(f)) {
        throw mmp::InputError("costs: cell (" + std::to_string(x) + ", " + std::to_string(y) + ") costs " +
                              std::to_string(c) + ", beyond float32 (inf blocks a cell)");
      }
      narrow[static_cast<std::size_t>(y * v.shape(1) + x)] = f;
    }
  }
  return mmp::CellCosts::for_grid(grid, narrow.data(), grid.width());
}

void set_costs(mmp::SearchOptions& opt, const py::object& costs) {
  if (costs.is_none()) return;
  if (!py::isinstance<mmp::CellCosts>(costs)) {
    throw mmp::InputError("costs must be a CellCosts (mmp_astar.search takes arrays), got " +
                          std::string(py::str(py::type::of(costs).attr("__name__"))));
  }
  opt.costs = std::shared_ptr<const mmp::CellCosts>(costs.cast<std::shared_ptr<mmp::CellCosts>>());
}

std::shared_ptr<mmp::BlockLabels> block_labels_from_array(const py::array& arr) {
  if (arr.ndim() != 2) {
    throw mmp::InputError("block labels must be a 2-D integer array indexed [y, x], got " + std::to_string(arr.ndim()) +
                          " dimensions");
  }
  const char kind = arr.dtype().kind();
  if (kind != 'i' && kind != 'u') {
    throw mmp::InputError(std::string("block labels must be an integer array, got dtype '") +
                          std::string(py::str(arr.dtype())) + "'");
  }
  py::array_t<std::int64_t, py::array::c_style> wide = arr.attr("astype")("int64");
  const auto v = wide.unchecked<2>();
  const py::ssize_t h = v.shape(0), w = v.shape(1);
  std::vector<std::int32_t> narrow(static_cast<std::size_t>(w * h));
  for (py::ssize_t y = 0; y < h; ++y) {
    for (py::ssize_t x = 0; x < w; ++x) {
      const std::int64_t l = v(y, x);
      if (l < std::numeric_limits<std::int32_t>::min() || l > std::numeric_limits<std::int32_t>::max()) {
        throw mmp::InputError("block label " + std::to_string(l) + " at (" + std::to_string(x) + ", " +
                              std::to_string(y) + ") does not fit int32");
      }
      narrow[static_cast<std::size_t>(y * w + x)] = static_cast<std::int32_t>(l);
    }
  }
  return std::make_shared<mmp::BlockLabels>(w, h, narrow.data(), w);
}

void set_corridor(mmp::SearchOptions& opt, const py::object& labels,
                  const std::optional<std::vector<std::int64_t>>& allowed) {
  if (labels.is_none() && !allowed) return;
  if (labels.is_none() || !allowed) {
    throw mmp::InputError("corridor: give both labels and allowed_labels, or neither");
  }
  std::shared_ptr<mmp::BlockLabels> bl;
  if (py::isinstance<mmp::BlockLabels>(labels)) {
    bl = labels.cast<std::shared_ptr<mmp::BlockLabels>>();
  } else if (py::isinstance<py::array>(labels)) {
    bl = block_labels_from_array(labels.cast<py::array>());
  } else {
    throw mmp::InputError("corridor labels must be a BlockLabels or a 2-D integer array, got " +
                          std::string(py::str(py::type::of(labels).attr("__name__"))));
  }
  opt.corridor = std::make_shared<const mmp::Corridor>(mmp::make_corridor(std::move(bl), *allowed));
}

}  // namespace mmp_bindings
