// Conversions shared by the binding files of mmp_astar._core (bind_*.cpp):
// (x, y) pairs to cells and back, NumPy arrays to maps, costs and block
// labels, and the search option keywords every searching entry point takes.
// Internal to the binding; not installed.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "mmp/block_labels.hpp"
#include "mmp/cell_costs.hpp"
#include "mmp/compat.hpp"
#include "mmp/errors.hpp"
#include "mmp/grid.hpp"
#include "mmp/search.hpp"

namespace mmp_bindings {

namespace py = pybind11;
using mmp::Cell;

using Point = std::pair<std::int64_t, std::int64_t>;

Cell to_cell(const Point& p, const char* what);
std::vector<Cell> to_cells(const std::vector<Point>& ps, const char* what);
py::list to_list(const std::vector<Cell>& cells);
py::tuple to_tuple(const Cell& c);

// Occupancy array [y, x], nonzero (or NaN) = blocked. Bool and uint8 arrays
// are read as they are; other numeric dtypes are compared with zero.
mmp::Grid grid_from_array(const py::array& arr);

// Travel costs for `grid` from a 2-D numeric array [y, x] of its shape,
// converted to float32 (the core's type): a finite value too large for
// float32 is refused rather than read as +inf (blocked). Bool and
// non-numeric dtypes are refused: a mask is not a cost.
std::shared_ptr<const mmp::CellCosts> costs_from_array(const mmp::Grid& grid, const py::object& obj);

// The costs keyword of a search: None, or CellCosts made for the map.
void set_costs(mmp::SearchOptions& opt, const py::object& costs);

// Block labels from an integer array [y, x] (any integer dtype whose values
// fit int32; the core copies them into its padded layout).
std::shared_ptr<mmp::BlockLabels> block_labels_from_array(const py::array& arr);

// The corridor keywords (labels: a BlockLabels or an integer array [y, x];
// allowed_labels: label ids) as core options; both None = no corridor.
void set_corridor(mmp::SearchOptions& opt, const py::object& labels,
                  const std::optional<std::vector<std::int64_t>>& allowed);

// The search options as Python passes them, one keyword each, after an
// entry point's own arguments: named and defaulted (mmp::SearchOptions{}'s
// values) in option_keywords, typed and converted in with_options. Every
// entry point that searches (search_grid, Searcher.search, search_batch) is
// bound through def_with_options, so they cannot drift apart.

// The keywords, in with_options' parameter order.
inline auto option_keywords() {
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

}  // namespace mmp_bindings
