// mmp_astar._core: a thin translation layer between Python and the C++ core.
// It converts arguments (NumPy arrays, (x, y) pairs, option keywords) and
// results, maps mmp::InputError to mmp_astar.errors.InputError, and releases
// the GIL while searching. No planning logic lives here.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "mmp/block_abstraction.hpp"
#include "mmp/cell_costs.hpp"
#include "mmp/coarse_route.hpp"
#include "mmp/compat.hpp"
#include "mmp/corridor_search.hpp"
#include "mmp/errors.hpp"
#include "mmp/inflation.hpp"
#include "mmp/io.hpp"
#include "mmp/limits.hpp"
#include "mmp/method_defaults.hpp"
#include "mmp/obstacles.hpp"
#include "mmp/result_json.hpp"
#include "mmp/search.hpp"

namespace py = pybind11;
using mmp::Cell;

namespace {

using Point = std::pair<std::int64_t, std::int64_t>;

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

// Occupancy array [y, x], nonzero (or NaN) = blocked. Bool and uint8 arrays
// are read as they are; other numeric dtypes are compared with zero.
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

// Travel costs for `grid` from a 2-D numeric array [y, x] of its shape,
// converted to float32 (the core's type): a finite value too large for
// float32 is refused rather than read as +inf (blocked). Bool and
// non-numeric dtypes are refused: a mask is not a cost.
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

// The costs keyword of a search: None, or CellCosts made for the map.
void set_costs(mmp::SearchOptions& opt, const py::object& costs) {
  if (costs.is_none()) return;
  if (!py::isinstance<mmp::CellCosts>(costs)) {
    throw mmp::InputError("costs must be a CellCosts (mmp_astar.search takes arrays), got " +
                          std::string(py::str(py::type::of(costs).attr("__name__"))));
  }
  opt.costs = std::shared_ptr<const mmp::CellCosts>(costs.cast<std::shared_ptr<mmp::CellCosts>>());
}

// A float32 array [y, x] filled by fill(mask, out) with the GIL released,
// the mask read in place: a Grid's own cells, or a 2-D bool or uint8 array
// with contiguous rows (nonzero = blocked; mmp_astar.costs makes it so).
template <class Fill>
py::array_t<float> over_mask(const py::object& occupancy, Fill fill) {
  mmp::MaskView m;
  py::array arr;  // keeps the array alive while the GIL is released
  if (py::isinstance<mmp::Grid>(occupancy)) {
    m = mmp::mask_of(occupancy.cast<const mmp::Grid&>());
  } else {
    if (!py::isinstance<py::array>(occupancy))
      throw mmp::InputError("occupancy must be a 2-D bool array [y, x] or a Grid, got " +
                            std::string(py::str(py::type::of(occupancy).attr("__name__"))));
    arr = occupancy.cast<py::array>();
    const char kind = arr.dtype().kind();
    if (arr.ndim() != 2 || !(kind == 'b' || (kind == 'u' && arr.dtype().itemsize() == 1)))
      throw mmp::InputError("occupancy must be a 2-D bool or uint8 array [y, x], got " + std::to_string(arr.ndim()) +
                            "-D " + std::string(py::str(arr.dtype())));
    mmp::check_map_size(arr.shape(1), arr.shape(0));
    if (arr.strides(1) != 1 || arr.strides(0) < arr.shape(1))
      throw mmp::InputError("occupancy rows must be contiguous (numpy.ascontiguousarray)");
    m = mmp::MaskView{static_cast<const std::uint8_t*>(arr.data()), arr.shape(1), arr.shape(0), arr.strides(0)};
  }
  py::array_t<float> out({static_cast<py::ssize_t>(m.height), static_cast<py::ssize_t>(m.width)});
  float* o = out.mutable_data();
  {
    py::gil_scoped_release release;
    fill(m, o);
  }
  return out;
}

py::array_t<bool> occupancy_of(const mmp::Grid& g) {
  py::array_t<bool> out({static_cast<py::ssize_t>(g.height()), static_cast<py::ssize_t>(g.width())});
  auto v = out.mutable_unchecked<2>();
  for (std::int32_t y = 0; y < g.height(); ++y)
    for (std::int32_t x = 0; x < g.width(); ++x) v(y, x) = g.blocked(x, y);
  return out;
}

// The search options as Python passes them, one keyword each, after an
// entry point's own arguments: named and defaulted (mmp::SearchOptions{}'s
// values) in option_keywords, typed and converted in with_options. Every
// entry point that searches (search_grid, Searcher.search, search_batch) is
// bound through def_with_options, so they cannot drift apart.

// The keywords, in with_options' parameter order.
auto option_keywords() {
  const mmp::SearchOptions d;
  return std::make_tuple(
      py::arg("alpha") = d.alpha, py::arg("heuristic") = std::string(mmp::to_string(d.heuristic)),
      py::arg("diagonal") = std::string(mmp::to_string(d.diagonal)), py::arg("weight") = d.weight,
      py::arg("prefer_larger_g") = d.prefer_larger_g, py::arg("skip_stale") = d.skip_stale,
      py::arg("switch_on_free_only") = d.switch_on_free_only, py::arg("admissible_finish") = d.admissible_finish,
      py::arg("record_sets") = d.record_sets, py::arg("compat") = std::string(mmp::to_string(d.compat)),
      py::arg("decay") = std::string(mmp::to_string(d.decay)), py::arg("labels") = py::none(),
      py::arg("allowed_labels") = py::none(), py::arg("max_operations") = d.max_operations,
      py::arg("time_limit") = d.time_limit, py::arg("cancel") = py::none(), py::arg("costs") = py::none());
}

void set_corridor(mmp::SearchOptions& opt, const py::object& labels,
                  const std::optional<std::vector<std::int64_t>>& allowed);

// f(options, args...) as a callable of (args..., the keywords). The options
// come first in f so that its other parameter types can be deduced; names
// are parsed before f runs (decay, heuristic, diagonal, compat), so a bad one
// is reported before any point is converted. The Python layer
// (mmp_astar/options.py) has checked every value already; these checks are
// for direct callers of _core.
template <class F, class R, class... Args>
auto with_options(F f, R (F::*)(const mmp::SearchOptions&, Args...) const) {
  return [f = std::move(f)](Args... args, double alpha, const std::string& heuristic, const std::string& diagonal,
                            double weight, bool prefer_larger_g, bool skip_stale, bool switch_on_free_only,
                            bool admissible_finish, bool record_sets, const std::string& compat,
                            const std::string& decay, const py::object& labels,
                            const std::optional<std::vector<std::int64_t>>& allowed_labels, std::int64_t max_operations,
                            double time_limit, const py::object& cancel, const py::object& costs) -> R {
    mmp::SearchOptions o;
    o.decay = mmp::parse_decay(decay);
    o.alpha = alpha;
    o.heuristic = mmp::parse_heuristic(heuristic);
    o.diagonal = mmp::parse_diagonal(diagonal);
    o.weight = weight;
    o.prefer_larger_g = prefer_larger_g;
    o.skip_stale = skip_stale;
    o.switch_on_free_only = switch_on_free_only;
    o.admissible_finish = admissible_finish;
    o.record_sets = record_sets;
    o.compat = mmp::parse_compat(compat);
    o.max_operations = max_operations;
    o.time_limit = time_limit;
    if (!cancel.is_none()) {
      if (!py::isinstance<mmp::CancelToken>(cancel)) {
        throw mmp::InputError("cancel must be a CancelToken, got " +
                              std::string(py::str(py::type::of(cancel).attr("__name__"))));
      }
      o.cancel = cancel.cast<std::shared_ptr<mmp::CancelToken>>();
    }
    set_corridor(o, labels, allowed_labels);
    set_costs(o, costs);
    return f(o, std::forward<Args>(args)...);
  };
}

// Binds f (a lambda taking the options first) as `name` on a module or a
// class: its own arguments (`own`, py::kw_only() included), then the option
// keywords.
template <class Scope, class F, class... Own>
void def_with_options(Scope& scope, const char* name, F f, const Own&... own) {
  std::apply(
      [&](const auto&... keywords) {
        scope.def(name, with_options(std::move(f), &F::operator()), own..., keywords...);
      },
      option_keywords());
}

// Block labels from an integer array [y, x] (any integer dtype whose values
// fit int32; the core copies them into its padded layout).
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

// The corridor keywords (labels: a BlockLabels or an integer array [y, x];
// allowed_labels: label ids) as core options; both None = no corridor.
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

// One search with Python's points converted; the GIL is released while the
// core runs.
mmp::SearchResult search_one(mmp::Searcher& s, const mmp::SearchOptions& opt, const Point& start, const Point& goal,
                             const std::vector<Point>& waypoints) {
  const Cell a = to_cell(start, "start"), b = to_cell(goal, "goal");
  const auto ws = to_cells(waypoints, "waypoint");
  py::gil_scoped_release release;
  return s.search(a, b, ws, opt);
}

// The block corridor in one native call (corridor_search.hpp): a searcher
// made once per map and options (the option keywords parsed then), whose
// search(start, goal) takes only the two cells.
void bind_corridor_search(py::module_& m) {
  py::class_<mmp::CorridorSearchResult, mmp::SearchResult>(
      m, "CorridorSearchResult", "A corridor query's SearchResult with the guide's part beside it.")
      .def_readonly("guide_operations", &mmp::CorridorSearchResult::guide_operations)
      .def_readonly("guide_build_operations", &mmp::CorridorSearchResult::guide_build_operations)
      .def_readonly("route_nodes", &mmp::CorridorSearchResult::route_nodes)
      .def_readonly("corridor_nodes", &mmp::CorridorSearchResult::corridor_nodes)
      .def_readonly("node_count", &mmp::CorridorSearchResult::node_count)
      .def_readonly("guide_seconds", &mmp::CorridorSearchResult::guide_seconds)
      .def_readonly("search_seconds", &mmp::CorridorSearchResult::search_seconds);
  py::class_<mmp::CorridorSearcher>(m, "CorridorSearcher",
                                    "Route, corridor and corridor search in one call (keeps the grid alive).")
      .def(
          "search",
          [](mmp::CorridorSearcher& self, const Point& start, const Point& goal) {
            const Cell a = to_cell(start, "start"), b = to_cell(goal, "goal");
            py::gil_scoped_release release;
            return self.search(a, b);
          },
          py::arg("start"), py::arg("goal"))
      .def("cancel", &mmp::CorridorSearcher::cancel)
      .def_property_readonly("ring", [](const mmp::CorridorSearcher& c) { return c.spec().ring; })
      .def_property_readonly("block", [](const mmp::CorridorSearcher& c) { return c.spec().block; })
      .def_property_readonly("rep_clearance", [](const mmp::CorridorSearcher& c) { return c.spec().rep_clearance; });
  def_with_options(
      m, "corridor_searcher",
      [](const mmp::SearchOptions& opt, const mmp::Grid& grid, std::int64_t ring, std::int64_t block,
         std::int64_t rep_clearance) {
        return std::make_unique<mmp::CorridorSearcher>(grid, mmp::CorridorSpec{ring, block, rep_clearance}, opt);
      },
      py::arg("grid"), py::kw_only(), py::arg("ring"), py::arg("block"), py::arg("rep_clearance") = 0,
      py::keep_alive<0, 1>());
}

py::list barrier_list(const std::vector<mmp::Barrier>& bs) {
  py::list out;
  for (const auto& b : bs) out.append(py::make_tuple(b.line, b.from, b.to));
  return out;
}

// A read-only NumPy view of `data` (no copy) that keeps `owner` alive.
template <class T>
py::array readonly_view(const T* data, std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides,
                        const py::object& owner) {
  py::array out(py::dtype::of<T>(), std::move(shape), std::move(strides), data, owner);
  out.attr("setflags")(py::arg("write") = false);
  return out;
}

// A property giving one of a BlockAbstraction's arrays as a read-only view:
// 1-D (columns 0) or rows of `columns` values.
template <class T>
auto abstraction_array(const std::vector<T>& (mmp::BlockAbstraction::*get)() const, py::ssize_t columns) {
  return [get, columns](py::object self) {
    const std::vector<T>& v = (self.cast<const mmp::BlockAbstraction&>().*get)();
    const auto size = static_cast<py::ssize_t>(v.size()), item = static_cast<py::ssize_t>(sizeof(T));
    if (columns == 0) return readonly_view(v.data(), {size}, {item}, self);
    return readonly_view(v.data(), {size / columns, columns}, {columns * item, item}, self);
  };
}

// The abstraction of a grid, from the grid's cache (built on the first call
// for these parameters, without the GIL: the bench's threads share a grid).
std::shared_ptr<mmp::BlockAbstraction> cached_abstraction(const mmp::Grid& grid, std::int64_t block,
                                                          const std::string& diagonal, std::int64_t rep_clearance) {
  mmp::BlockAbstractionParams p;
  p.block = block;
  p.diagonal = mmp::parse_diagonal(diagonal);
  p.rep_clearance = rep_clearance;
  py::gil_scoped_release release;
  // The holder type pybind11 knows; the object is never changed through it.
  return std::const_pointer_cast<mmp::BlockAbstraction>(mmp::block_abstraction_of(grid, p));
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "Native core of mmp_astar (grid, obstacles, search, loaders).";

  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const mmp::InputError& e) {
      py::object cls = py::module_::import("mmp_astar.errors").attr("InputError");
      // A message may quote bytes of the input that are not UTF-8 (PyErr_SetString
      // would then raise UnicodeDecodeError instead): decode them with replacement.
      const std::string what = e.what();
      py::object msg = py::reinterpret_steal<py::object>(
          PyUnicode_DecodeUTF8(what.data(), static_cast<Py_ssize_t>(what.size()), "replace"));
      PyErr_SetObject(cls.ptr(), msg.ptr());
    }
  });

  py::class_<mmp::CellCosts, std::shared_ptr<mmp::CellCosts>>(
      m, "CellCosts", "Travel costs of one map's cells (made for a Grid; float32, inf = blocked).")
      .def(py::init([](const mmp::Grid& grid, const py::object& costs) {
             return std::const_pointer_cast<mmp::CellCosts>(costs_from_array(grid, costs));
           }),
           py::arg("grid"), py::arg("costs"),
           "From a 2-D number array [y, x] of the grid's shape: free cells cost >= 1 or inf (blocked).")
      .def_property_readonly("width", &mmp::CellCosts::width)
      .def_property_readonly("height", &mmp::CellCosts::height)
      .def_property_readonly("least", &mmp::CellCosts::least,
                             "The least finite cost (1 when none): the heuristics' scale.")
      .def_property_readonly(
          "values",
          [](const mmp::CellCosts& c) {
            py::array_t<float> out({static_cast<py::ssize_t>(c.height()), static_cast<py::ssize_t>(c.width())});
            auto v = out.mutable_unchecked<2>();
            for (std::int32_t y = 0; y < c.height(); ++y)
              for (std::int32_t x = 0; x < c.width(); ++x) v(y, x) = c.at(x, y);
            return out;
          },
          "A float32 array [y, x] (a copy): inf on blocked cells.");

  py::class_<mmp::Grid>(m, "Grid", "Occupancy grid; cell (x, y), x the column, y the row.")
      .def(py::init([](const py::array& occupancy, const py::object& costs) {
             mmp::Grid grid = grid_from_array(occupancy);
             if (!costs.is_none()) {
               grid.set_costs(py::isinstance<mmp::CellCosts>(costs)
                                  ? std::shared_ptr<const mmp::CellCosts>(costs.cast<std::shared_ptr<mmp::CellCosts>>())
                                  : costs_from_array(grid, costs));
             }
             return grid;
           }),
           py::arg("occupancy"), py::kw_only(), py::arg("costs") = py::none(),
           "From a 2-D array [y, x], nonzero = blocked; costs: a number array of the same shape (free cells "
           ">= 1, inf = blocked) or CellCosts.")
      .def_property_readonly(
          "costs", [](const mmp::Grid& g) { return std::const_pointer_cast<mmp::CellCosts>(g.costs()); },
          "The map's CellCosts, or None: every move costs its length.")
      .def_property_readonly("width", &mmp::Grid::width)
      .def_property_readonly("height", &mmp::Grid::height)
      .def_property_readonly("occupancy", &occupancy_of, "A bool array [y, x] (a copy).")
      .def(
          "occupancy_view",
          [](py::object self, bool writeable) {
            auto& g = self.cast<mmp::Grid&>();
            const auto stride = static_cast<py::ssize_t>(g.stride());
            const std::vector<py::ssize_t> shape{g.height(), g.width()}, strides{stride, 1};
            if (!writeable) {  // no write to count; NumPy will not make it writable again
              py::array view(py::dtype::of<bool>(), shape, strides, g.padded() + stride + 1, self);
              view.attr("flags").attr("writeable") = false;
              return view;
            }
            // Open until NumPy lets go of the array (and of every view of it): the
            // grid counts it open, and its closing as a write (Grid::close_view).
            g.open_view();
            auto* held = new py::object(self);
            py::capsule token(held, [](void* p) {
              auto* grid = static_cast<py::object*>(p);
              grid->cast<mmp::Grid&>().close_view();
              delete grid;
            });
            // bool dtype: NumPy stores only 0 (kFree) or 1 (kBlocked) through it.
            return py::array(py::dtype::of<bool>(), shape, strides, g.padded_mutable() + stride + 1, token);
          },
          py::kw_only(), py::arg("writeable") = true,
          "A bool array [y, x] over the grid's own cells (no copy; it keeps the grid alive): writes "
          "change the map for the next search. Not while a search on it runs. writeable=False: a "
          "read-only view.")
      .def_property_readonly(
          "cells_version",
          [](const mmp::Grid& g) -> py::object {
            if (g.open_views() != 0) return py::none();
            return py::make_tuple(g.serial(), g.write_count());
          },
          "(serial, write count): equal on two reads only if the cells were not written between "
          "them (serial: this grid among the process's grids); None while a writable occupancy_view "
          "is open (writes through it are counted when it closes).")
      .def("blocked",
           [](const mmp::Grid& g, std::int64_t x, std::int64_t y) {
             if (!g.in_bounds(x, y))
               throw mmp::InputError("cell (" + std::to_string(x) + ", " + std::to_string(y) + ") is outside the map");
             return g.blocked(static_cast<std::int32_t>(x), static_cast<std::int32_t>(y));
           })
      .def("block_abstraction", &cached_abstraction, py::arg("block"), py::kw_only(), py::arg("diagonal") = "always",
           py::arg("rep_clearance") = 0,
           "The (block, component) abstraction of this map, built on the first call for these parameters and "
           "kept with the grid for every later one (rebuilt if the cells changed since).")
      .def(
          "release_block_abstraction",
          [](const mmp::Grid& g, const mmp::BlockAbstraction& a) { return g.abstractions().release(a); },
          py::arg("abstraction"),
          "Lets go of this grid's abstraction (True if it held this one); its holders keep it, the next "
          "block_abstraction call builds again.")
      .def_property_readonly(
          "abstractions_cached", [](const mmp::Grid& g) { return g.abstractions().size(); },
          "Block abstractions this grid holds.")
      .def("__repr__", [](const mmp::Grid& g) {
        return "<Grid " + std::to_string(g.width()) + " x " + std::to_string(g.height()) + ">";
      });

  py::class_<mmp::TargetSwitch>(m, "TargetSwitch")
      .def_readonly("operation", &mmp::TargetSwitch::operation)
      .def_property_readonly("expanded", [](const mmp::TargetSwitch& s) { return to_tuple(s.expanded); })
      .def_property_readonly("reached", [](const mmp::TargetSwitch& s) { return to_tuple(s.reached); })
      .def_readonly("k", &mmp::TargetSwitch::k);

  py::class_<mmp::SearchResult>(m, "SearchResult", "The one result type of a search, with its metrics.")
      .def_readonly("found", &mmp::SearchResult::found)
      .def_property_readonly("path", [](const mmp::SearchResult& r) { return to_list(r.path); })
      .def_readonly("length", &mmp::SearchResult::length)
      .def_readonly("cost", &mmp::SearchResult::cost,
                    "Sum over the moves of step length x the entered cell's cost (== length without costs).")
      .def_readonly("operations", &mmp::SearchResult::operations)
      .def_readonly("storage", &mmp::SearchResult::storage)
      .def_readonly("expansions", &mmp::SearchResult::expansions)
      .def_readonly("peak_open", &mmp::SearchResult::peak_open)
      .def_readonly("target_switches", &mmp::SearchResult::target_switches)
      .def_readonly("rekeys", &mmp::SearchResult::rekeys,
                    "OPEN entries rewritten at target switches (eager re-keying; not in operations).")
      .def_readonly("corridor", &mmp::SearchResult::corridor)
      .def_readonly("corridor_fallback", &mmp::SearchResult::corridor_fallback)
      .def_readonly("corridor_operations", &mmp::SearchResult::corridor_operations)
      .def_readonly("corridor_refused", &mmp::SearchResult::corridor_refused,
                    "Generations the corridor refused (0: the corridor search was the full search).")
      .def_property_readonly("waypoints", [](const mmp::SearchResult& r) { return to_list(r.waypoints); })
      .def_property(
          "dropped_waypoints", [](const mmp::SearchResult& r) { return to_list(r.dropped_waypoints); },
          // Compat mode: the search drops nothing, so the Python search() records the filter's drops.
          [](mmp::SearchResult& r, const std::vector<Point>& cells) {
            r.dropped_waypoints = to_cells(cells, "waypoint");
          })
      .def_property_readonly(
          "heuristic", [](const mmp::SearchResult& r) { return std::string(mmp::to_string(r.heuristic)); },
          "The heuristic searched with (auto resolved by the move rule and the mode).")
      .def_readonly("switches", &mmp::SearchResult::switches)
      .def_property_readonly("closed_cells", [](const mmp::SearchResult& r) { return to_list(r.closed_cells); })
      .def_property_readonly("open_cells", [](const mmp::SearchResult& r) { return to_list(r.open_cells); })
      .def_property_readonly("stopped",
                             [](const mmp::SearchResult& r) {
                               // Why a bound or a cancel stopped it: "operations", "time", "cancelled"; None.
                               if (r.stopped == mmp::Stop::None) return py::object(py::none());
                               return py::object(py::str(mmp::to_string(r.stopped)));
                             })
      .def_readonly("wall_time_s", &mmp::SearchResult::wall_time_s)
      .def("to_json", [](const mmp::SearchResult& r) { return mmp::to_json(r); })
      .def("__repr__", [](const mmp::SearchResult& r) {
        return "<SearchResult found=" + std::string(r.found ? "True" : "False") +
               " length=" + std::to_string(r.length) + " operations=" + std::to_string(r.operations) +
               " storage=" + std::to_string(r.storage) + ">";
      });

  py::class_<mmp::BlockLabels, std::shared_ptr<mmp::BlockLabels>>(
      m, "BlockLabels",
      "Per-cell block labels of one map (negative = no block), built once for many corridor searches.")
      .def(py::init([](const py::array& labels) { return block_labels_from_array(labels); }), py::arg("labels"),
           "From a 2-D integer array [y, x].")
      .def_property_readonly("width", &mmp::BlockLabels::width)
      .def_property_readonly("height", &mmp::BlockLabels::height)
      .def_property_readonly("label_count", &mmp::BlockLabels::label_count, "The largest label + 1.");

  using Abstraction = mmp::BlockAbstraction;
  py::class_<Abstraction, std::shared_ptr<Abstraction>>(
      m, "BlockAbstraction",
      "The (block, component) abstraction of one map: node labels, edges with portals, representatives "
      "(docs/design.md section 8.5). Arrays are read-only views that keep it alive.")
      .def(py::init(
               [](const mmp::Grid& grid, std::int64_t block, const std::string& diagonal, std::int64_t rep_clearance) {
                 mmp::BlockAbstractionParams p;
                 p.block = block;
                 p.diagonal = mmp::parse_diagonal(diagonal);
                 p.rep_clearance = rep_clearance;
                 py::gil_scoped_release release;
                 return std::make_shared<Abstraction>(grid, p);
               }),
           py::arg("grid"), py::arg("block"), py::kw_only(), py::arg("diagonal") = "always",
           py::arg("rep_clearance") = 0, "Built now, outside the grid's cache.")
      .def_property_readonly("width", &Abstraction::width)
      .def_property_readonly("height", &Abstraction::height)
      .def_property_readonly("block", [](const Abstraction& a) { return a.params().block; })
      .def_property_readonly("diagonal", [](const Abstraction& a) { return mmp::to_string(a.params().diagonal); })
      .def_property_readonly("rep_clearance", [](const Abstraction& a) { return a.params().rep_clearance; })
      .def_property_readonly("gap_cap", &Abstraction::gap_cap)
      .def_property_readonly("node_count", &Abstraction::node_count)
      .def_property_readonly("edge_count", &Abstraction::edge_count)
      .def_property_readonly("cells_labelled", &Abstraction::cells_labelled)
      .def_property_readonly("build_operations", &Abstraction::build_operations)
      .def_property_readonly("held_bytes", &Abstraction::held_bytes)
      .def_property_readonly("block_labels",
                             [](const Abstraction& a) { return std::const_pointer_cast<mmp::BlockLabels>(a.labels()); })
      .def_property_readonly("labels",
                             [](py::object self) {
                               const auto& a = self.cast<const Abstraction&>();
                               const auto stride = static_cast<py::ssize_t>(a.width()) + 2;
                               const auto item = static_cast<py::ssize_t>(sizeof(std::int32_t));
                               return readonly_view(a.labels()->padded() + stride + 1, {a.height(), a.width()},
                                                    {stride * item, item}, self);
                             })
      .def_property_readonly("gap",
                             [](py::object self) {
                               const auto& a = self.cast<const Abstraction&>();
                               return readonly_view(a.gap().data(), {a.height(), a.width()},
                                                    {static_cast<py::ssize_t>(a.width()), py::ssize_t{1}}, self);
                             })
      .def_property_readonly("edge_lo", abstraction_array(&Abstraction::edge_lo, 0))
      .def_property_readonly("edge_hi", abstraction_array(&Abstraction::edge_hi, 0))
      .def_property_readonly("portals", abstraction_array(&Abstraction::portals, 4),
                             "(x_lo, y_lo, x_hi, y_hi) per edge.")
      .def_property_readonly("adj_offsets", abstraction_array(&Abstraction::adj_offsets, 0))
      .def_property_readonly("adj_targets", abstraction_array(&Abstraction::adj_targets, 0))
      .def_property_readonly("reps", abstraction_array(&Abstraction::reps, 2), "(x, y) per node.")
      .def(
          "neighbours",
          [](const Abstraction& a, std::int64_t u) {
            if (u < 0 || u >= a.node_count())
              throw mmp::InputError("node " + std::to_string(u) + " is not in 0.." +
                                    std::to_string(a.node_count() - 1));
            const auto& off = a.adj_offsets();
            const auto& t = a.adj_targets();
            return std::vector<std::int32_t>(t.begin() + off[static_cast<std::size_t>(u)],
                                             t.begin() + off[static_cast<std::size_t>(u) + 1]);
          },
          py::arg("node"), "The node's neighbours, ascending.")
      .def(
          "portal",
          [](const Abstraction& a, std::int64_t lo, std::int64_t hi) {
            const std::int64_t e = a.find_edge(lo, hi);
            if (e < 0) throw py::key_error("no edge (" + std::to_string(lo) + ", " + std::to_string(hi) + ")");
            const std::int32_t* p = a.portals().data() + 4 * e;
            return py::make_tuple(py::make_tuple(p[0], p[1]), py::make_tuple(p[2], p[3]));
          },
          py::arg("lo"), py::arg("hi"), "The crossing ((x, y) in lo, (x, y) in hi) of edge (lo, hi), lo < hi.")
      .def(
          "coarse_route",
          [](const Abstraction& a, std::int64_t s, std::int64_t g, const Point& start, const Point& goal) {
            if (s < 0 || s >= a.node_count() || g < 0 || g >= a.node_count())
              throw mmp::InputError("coarse route nodes (" + std::to_string(s) + ", " + std::to_string(g) +
                                    ") are not in 0.." + std::to_string(a.node_count() - 1));
            const Cell cs = to_cell(start, "coarse route start"), cg = to_cell(goal, "coarse route goal");
            mmp::CoarseRoute r;
            {
              py::gil_scoped_release release;
              r = mmp::coarse_route(a, static_cast<std::int32_t>(s), static_cast<std::int32_t>(g), cs, cg);
            }
            py::object nodes = r.found ? py::object(py::cast(r.nodes)) : py::object(py::none());
            return py::make_tuple(nodes, r.pops, r.generated);
          },
          py::arg("s"), py::arg("g"), py::arg("start"), py::arg("goal"),
          "The coarse A* from node s (at cell start) to node g (at cell goal), coarse_route.hpp: "
          "(node route or None, pops, nodes generated).")
      .def(
          "corridor_rings",
          [](const Abstraction& a, const std::vector<std::int64_t>& seed, std::int64_t ring) {
            std::vector<std::int32_t> nodes;
            for (const std::int64_t n : seed) {
              if (n < 0 || n >= a.node_count())
                throw mmp::InputError("corridor node " + std::to_string(n) + " is not in 0.." +
                                      std::to_string(a.node_count() - 1));
              nodes.push_back(static_cast<std::int32_t>(n));
            }
            mmp::CorridorNodes c;
            {
              py::gil_scoped_release release;
              c = mmp::corridor_rings(a, nodes, ring);
            }
            return py::make_tuple(py::tuple(py::cast(c.allowed)), c.work);
          },
          py::arg("seed"), py::arg("ring"),
          "The seed nodes and ring rings of their neighbours, coarse_route.hpp: (sorted node ids, "
          "neighbour-list entries read).")
      .def(
          "corridor",
          [](const Abstraction& a, const Point& start, const Point& goal, std::int64_t ring) {
            const Cell cs = to_cell(start, "start"), cg = to_cell(goal, "goal");
            mmp::BlockCorridor c;
            {
              py::gil_scoped_release release;
              c = mmp::block_corridor(a, cs, cg, ring);
            }
            return py::make_tuple(py::tuple(py::cast(c.allowed)), c.route_nodes, c.guide_operations);
          },
          py::arg("start"), py::arg("goal"), py::arg("ring"),
          "The block corridor of one query, coarse_route.hpp block_corridor: (sorted node ids, route nodes "
          "(0: no route), guide operations).")
      .def("matches", &Abstraction::matches, py::arg("grid"),
           "Whether it was built from cells blocked exactly where the grid's are.")
      .def("__repr__", [](const Abstraction& a) {
        return "<BlockAbstraction " + std::to_string(a.width()) + " x " + std::to_string(a.height()) + " block " +
               std::to_string(a.params().block) + ": " + std::to_string(a.node_count()) + " nodes, " +
               std::to_string(a.edge_count()) + " edges>";
      });

  py::class_<mmp::CancelToken, std::shared_ptr<mmp::CancelToken>>(
      m, "CancelToken", "A flag another thread sets to stop the searches given it (cancel=...); stays set.")
      .def(py::init<>())
      .def("cancel", &mmp::CancelToken::cancel, "Stops every search given this token, now or later.")
      .def_property_readonly("cancelled", &mmp::CancelToken::cancelled);

  py::class_<mmp::Searcher> searcher(m, "Searcher", "Reusable search on one grid (keeps the grid alive).");
  searcher.def(py::init<const mmp::Grid&>(), py::arg("grid"), py::keep_alive<1, 2>());
  searcher.def("cancel", &mmp::Searcher::cancel,
               "Stops the search running on this Searcher now (stopped='cancelled'), or the next one if none "
               "runs; callable from another thread.");
  def_with_options(
      searcher, "search",
      [](const mmp::SearchOptions& opt, mmp::Searcher& self, const Point& start, const Point& goal,
         const std::vector<Point>& waypoints) { return search_one(self, opt, start, goal, waypoints); },
      py::arg("start"), py::arg("goal"), py::arg("waypoints") = std::vector<Point>{}, py::kw_only());

  bind_corridor_search(m);

  def_with_options(
      m, "search_grid",
      [](const mmp::SearchOptions& opt, const mmp::Grid& grid, const Point& start, const Point& goal,
         const std::vector<Point>& waypoints) {
        mmp::Searcher searcher(grid);
        return search_one(searcher, opt, start, goal, waypoints);
      },
      py::arg("grid"), py::arg("start"), py::arg("goal"), py::arg("waypoints") = std::vector<Point>{}, py::kw_only());

  def_with_options(
      m, "search_batch",
      [](const mmp::SearchOptions& opt, const mmp::Grid& grid,
         const std::vector<std::tuple<Point, Point, std::vector<Point>>>& queries, unsigned threads) {
        std::vector<mmp::QuerySpec> specs;
        specs.reserve(queries.size());
        for (const auto& q : queries) {
          specs.push_back({to_cell(std::get<0>(q), "start"), to_cell(std::get<1>(q), "goal"),
                           to_cells(std::get<2>(q), "waypoint")});
        }
        py::gil_scoped_release release;
        return mmp::search_batch(grid, specs, opt, threads);
      },
      py::arg("grid"), py::arg("queries"), py::kw_only(), py::arg("threads") = 0);

  m.def(
      "waypoint_weights",
      [](const std::string& decay, double alpha, const std::vector<Point>& targets) {
        return mmp::waypoint_weights(mmp::parse_decay(decay), alpha, to_cells(targets, "target"));
      },
      py::arg("decay"), py::arg("alpha"), py::arg("targets"),
      "Weights of the waypoint term per decay step k for the target list [start, w_1 .. w_n, goal].");
  m.def(
      "mode_options",
      [](const std::string& name) {
        mmp::SearchOptions o;
        mmp::apply_mode(name, o);
        py::dict out;
        out["prefer_larger_g"] = o.prefer_larger_g;
        out["skip_stale"] = o.skip_stale;
        return out;
      },
      py::arg("name"), "The option keywords a search mode stands for.");
  m.def(
      "resolve_heuristic",
      [](const std::string& heuristic, const std::string& diagonal, bool paper_rules) {
        return std::string(mmp::to_string(
            mmp::resolve_heuristic(mmp::parse_heuristic(heuristic), mmp::parse_diagonal(diagonal), paper_rules)));
      },
      py::arg("heuristic"), py::arg("diagonal"), py::arg("paper_rules"),
      "The heuristic `heuristic` stands for: itself, or for auto Euclidean under the paper's rules "
      "(reference mode, compat), else the move rule's tightest admissible one.");
  m.attr("DEFAULT_MODE") = std::string(mmp::kDefaultMode);
  m.attr("POLL_OPERATIONS") = mmp::kPollOperations;
  m.def("set_pool_cache_limit", &mmp::set_pool_cache_limit, py::arg("nbytes"),
        "Bytes of search pools kept for the next search on a map of the same shape "
        "(0 frees them and keeps none); returns the previous limit.");
  m.def("pool_cache_bytes", &mmp::pool_cache_bytes, "Bytes of search pools the cache holds now.");
  m.attr("DEFAULT_POOL_CACHE_BYTES") = mmp::kDefaultPoolCacheBytes;
  // The map limits (limits.hpp), for checks made before the core sees a map
  // (an image's header, in maps.py): spelled once, here.
  m.attr("MAX_SIDE") = mmp::limits::kMaxSide;
  m.attr("MAX_CELLS") = mmp::limits::kMaxCells;
  m.attr("MAX_YAML_BYTES") = mmp::limits::kMaxYamlBytes;  // a ROS map YAML, checked before reading
  // The method mmp-astar's defaults (method_defaults.hpp, design.md section 5.7): the
  // Planner, mmp plan and mmp bench read these, mmp_plan the same constants.
  m.attr("MMP_ASTAR_ALPHA") = mmp::kMmpAstarAlpha;
  m.attr("MMP_ASTAR_DECAY") = std::string(mmp::to_string(mmp::kMmpAstarDecay));
  // The block corridor's defaults and limits (method_defaults.hpp, coarse_route.hpp,
  // design.md section 5.8): guidance/planner.py and the coarse guide read these.
  m.attr("CORRIDOR_RING") = mmp::kCorridorRing;
  m.attr("CORRIDOR_BLOCK") = mmp::kCorridorBlock;
  m.attr("MAX_CORRIDOR_RING") = mmp::kMaxCorridorRing;
  m.attr("MAX_CORRIDOR_BLOCK") = mmp::kMaxCorridorBlock;

  // The abstraction's memory guard (block_abstraction.hpp): the coarse guide
  // refuses a map by it, as mmp_plan --corridor does.
  m.def("abstraction_bytes", &mmp::abstraction_bytes, py::arg("width"), py::arg("height"), py::arg("block"),
        "Peak bytes a block abstraction build of a width x height map in block x block blocks may take.");
  m.def("available_memory", &mmp::available_memory, "MemAvailable in bytes (-1: unknown).");
  m.def("check_abstraction_memory", &mmp::check_abstraction_memory, py::arg("width"), py::arg("height"),
        py::arg("block"), py::arg("limit"),
        "InputError when the build would take more than limit bytes (a negative limit is none).");
  m.def(
      "unreachable_result",
      [](const mmp::Grid& grid, const Point& start, const Point& goal, const std::string& heuristic) {
        mmp::SearchOptions o;
        o.heuristic = mmp::parse_heuristic(heuristic);  // recorded only: nothing is searched
        return mmp::unreachable_result(grid, to_cell(start, "start"), to_cell(goal, "goal"), o);
      },
      py::arg("grid"), py::arg("start"), py::arg("goal"), py::arg("heuristic") = "auto",
      "A corridor query's answer when its corridor found no route (coarse_route.hpp): not found, nothing searched.");
  m.def(
      "segment_free",
      [](const mmp::Grid& grid, const Point& a, const Point& b) {
        return mmp::segment_free(grid, to_cell(a, "segment start"), to_cell(b, "segment end"));
      },
      py::arg("grid"), py::arg("a"), py::arg("b"),
      "True when the straight segment between two cell centres meets no blocked cell.");

  py::class_<mmp::IrregularObstacle>(m, "IrregularObstacle")
      .def_property_readonly("kind",
                             [](const mmp::IrregularObstacle& o) { return std::string(mmp::kind_name(o.kind)); })
      .def_property_readonly("vertices",
                             [](const mmp::IrregularObstacle& o) {
                               py::list out;
                               for (const auto& v : o.vertices) out.append(py::make_tuple(v.x(), v.y()));
                               return out;
                             })
      .def_property_readonly("center",
                             [](const mmp::IrregularObstacle& o) { return py::make_tuple(o.center.x(), o.center.y()); })
      .def_readonly("radius", &mmp::IrregularObstacle::radius)
      .def_property_readonly("cells", [](const mmp::IrregularObstacle& o) { return to_list(o.cells); })
      .def_property_readonly("skeleton_horizontal",
                             [](const mmp::IrregularObstacle& o) {
                               return py::make_tuple(o.skeleton_horizontal.line, o.skeleton_horizontal.from,
                                                     o.skeleton_horizontal.to);
                             })
      .def_property_readonly("skeleton_vertical", [](const mmp::IrregularObstacle& o) {
        return py::make_tuple(o.skeleton_vertical.line, o.skeleton_vertical.from, o.skeleton_vertical.to);
      });

  py::class_<mmp::Scene>(m, "Scene")
      .def_readonly("grid", &mmp::Scene::grid)
      .def_readonly("name", &mmp::Scene::name)
      .def_readonly("format", &mmp::Scene::format)
      .def_readonly("has_barriers", &mmp::Scene::has_barriers)
      .def_property_readonly("compat", [](const mmp::Scene& s) { return std::string(mmp::to_string(s.compat)); })
      .def_property_readonly("horizontal_barriers", [](const mmp::Scene& s) { return barrier_list(s.horizontal); })
      .def_property_readonly("vertical_barriers", [](const mmp::Scene& s) { return barrier_list(s.vertical); })
      .def_readonly("irregular_obstacles", &mmp::Scene::irregular)
      .def_property_readonly(
          "frame",
          [](const mmp::Scene& s) {
            // (resolution, origin x, origin y) of a ROS map's world frame, or None.
            if (!s.frame) return py::object(py::none());
            return py::object(py::make_tuple(s.frame->resolution, s.frame->origin.x(), s.frame->origin.y()));
          })
      .def_property_readonly("queries", [](const mmp::Scene& s) {
        py::list out;
        for (const auto& q : s.queries) {
          out.append(py::make_tuple(
              to_tuple(q.start), to_tuple(q.goal),
              std::isnan(q.optimal_length) ? py::object(py::none()) : py::object(py::float_(q.optimal_length))));
        }
        return out;
      });

  m.def(
      "parse_point",
      [](const std::string& text, const std::string& what) { return to_tuple(mmp::parse_point(text, what)); },
      py::arg("text"), py::arg("what"), "\"X,Y\" -> (x, y); InputError naming `what` otherwise.");
  m.def(
      "parse_points",
      [](const std::string& text, const std::string& what) { return to_list(mmp::parse_points(text, what)); },
      py::arg("text"), py::arg("what"), "\"X,Y;X,Y\" -> [(x, y), ...].");
  m.def(
      "locate_query",
      [](const std::vector<std::size_t>& query_counts, std::optional<std::int64_t> map_index,
         std::optional<std::int64_t> query_index, const std::string& source) {
        // None = flag absent; a negative index given explicitly is an error, not "absent".
        for (const auto& [flag, v] : {std::pair{"--map-index", map_index}, std::pair{"--query-index", query_index}}) {
          if (v && *v < 0) throw mmp::InputError(std::string(flag) + " must be >= 0, got " + std::to_string(*v));
        }
        const mmp::QueryLocation at =
            mmp::locate_query(query_counts, map_index.value_or(-1), query_index.value_or(-1), source);
        return py::make_tuple(at.scene, at.query);
      },
      py::arg("query_counts"), py::arg("map_index"), py::arg("query_index"), py::arg("source"),
      "(scene, query) named by --map-index / --query-index (None = absent), as mmp_plan reads them.");
  m.def(
      "load_maps",
      [](const std::string& path, const std::string& compat, const std::string& unknown) {
        const mmp::Compat c = mmp::parse_compat(compat);
        const mmp::UnknownRule u = mmp::parse_unknown_rule(unknown);
        py::gil_scoped_release release;
        return mmp::load_maps(path, c, u);
      },
      py::arg("path"), py::arg("compat") = "off", py::arg("unknown") = "blocked",
      "Scenes in a .json, .map, .scen or ROS .yaml/.yml file, as mmp_plan reads them (compat llm-astar: "
      "zero-length barriers off the grid; unknown: a ROS map's unknown cells, blocked or free). Python's "
      "load_maps reads ROS maps itself (PNG too); this is the native reader, for parity checks.");
  m.def(
      "parse_json_maps",
      [](const std::string& text, const std::string& source, const std::string& compat) {
        return mmp::parse_json_maps(text, source, mmp::parse_compat(compat));
      },
      py::arg("text"), py::arg("source") = "<string>", py::arg("compat") = "off");
  m.def(
      "parse_compat", [](const std::string& name) { return std::string(mmp::to_string(mmp::parse_compat(name))); },
      py::arg("name"), "The compat mode's name (off, llm-astar); InputError for any other.");
  m.def(
      "llm_astar_waypoints",
      [](const mmp::Grid& grid, const std::vector<std::tuple<std::int32_t, std::int32_t, std::int32_t>>& horizontal,
         const std::vector<std::tuple<std::int32_t, std::int32_t, std::int32_t>>& vertical, const Point& start,
         const Point& goal, const std::vector<Point>& waypoints) {
        const auto barriers = [](const auto& list) {
          std::vector<mmp::Barrier> out;
          for (const auto& [line, from, to] : list) out.push_back(mmp::Barrier{line, from, to});
          return out;
        };
        const mmp::CompatWaypoints f =
            mmp::llm_astar_waypoints(grid, barriers(horizontal), barriers(vertical), to_cell(start, "start"),
                                     to_cell(goal, "goal"), to_cells(waypoints, "waypoint"));
        return py::make_tuple(to_list(f.waypoints), to_list(f.dropped));
      },
      py::arg("grid"), py::arg("horizontal_barriers"), py::arg("vertical_barriers"), py::arg("start"), py::arg("goal"),
      py::arg("waypoints"),
      "Compat llm-astar rule 2: (waypoints kept between start and goal, dropped) as the published code filters them.");
  m.def("parse_movingai_map", &mmp::parse_movingai_map, py::arg("text"), py::arg("source") = "<string>");
  m.def(
      "make_polygon",
      [](const std::vector<std::pair<double, double>>& vertices, std::int32_t width, std::int32_t height) {
        std::vector<Eigen::Vector2d> vs;
        for (const auto& v : vertices) vs.emplace_back(v.first, v.second);
        return mmp::make_polygon(std::move(vs), width, height);
      },
      py::arg("vertices"), py::arg("width"), py::arg("height"));
  m.def(
      "distance_transform",
      [](const py::object& occupancy, double resolution) {
        return over_mask(occupancy,
                         [resolution](const mmp::MaskView& m, float* o) { mmp::distance_transform(m, resolution, o); });
      },
      py::arg("occupancy"), py::arg("resolution") = 1.0,
      "Distance from each cell centre to the nearest blocked cell centre, times resolution (float32 [y, x]).");
  m.def(
      "inflate",
      [](const py::object& occupancy, double robot_radius, double inflation_radius, double cost_scaling_factor,
         double cost_travel_multiplier, double resolution) {
        const mmp::InflationOptions o{robot_radius, inflation_radius, cost_scaling_factor, cost_travel_multiplier,
                                      resolution};
        mmp::check_inflation_options(o);
        return over_mask(occupancy, [&o](const mmp::MaskView& m, float* out) { mmp::inflate(m, o, out); });
      },
      py::arg("occupancy"), py::arg("robot_radius"), py::arg("inflation_radius"), py::arg("cost_scaling_factor"),
      py::arg("cost_travel_multiplier"), py::arg("resolution"),
      "Nav2's inflation: travel cost per cell (float32 [y, x]), inf where blocked (mmp/inflation.hpp).");
  m.def(
      "make_circle",
      [](const std::pair<double, double>& c, double r, std::int32_t width, std::int32_t height) {
        return mmp::make_circle(Eigen::Vector2d(c.first, c.second), r, width, height);
      },
      py::arg("center"), py::arg("radius"), py::arg("width"), py::arg("height"));
}
