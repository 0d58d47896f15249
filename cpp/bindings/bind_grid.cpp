// mmp_astar._core: CellCosts and Grid.
#include "bind.hpp"
#include "convert.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "mmp/block_abstraction.hpp"
#include "mmp/cell_costs.hpp"
#include "mmp/grid.hpp"

namespace mmp_bindings {

namespace {

py::array_t<bool> occupancy_of(const mmp::Grid& g) {
  py::array_t<bool> out({static_cast<py::ssize_t>(g.height()), static_cast<py::ssize_t>(g.width())});
  auto v = out.mutable_unchecked<2>();
  for (std::int32_t y = 0; y < g.height(); ++y)
    for (std::int32_t x = 0; x < g.width(); ++x) v(y, x) = g.blocked(x, y);
  return out;
}

// The abstraction of a grid, from the grid's cache (built on the first call
// for these parameters, without the GIL: the bench's threads share a grid).
// With costs (a CellCosts made for this grid's shape), the abstraction of the
// cells they leave free, kept apart from the one without (its own key).
std::shared_ptr<mmp::BlockAbstraction> cached_abstraction(const mmp::Grid& grid, std::int64_t block,
                                                          const std::string& diagonal, std::int64_t rep_clearance,
                                                          const std::shared_ptr<mmp::CellCosts>& costs) {
  mmp::BlockAbstractionParams p;
  p.block = block;
  p.diagonal = mmp::parse_diagonal(diagonal);
  p.rep_clearance = rep_clearance;
  const std::shared_ptr<const mmp::CellCosts> held = costs;
  py::gil_scoped_release release;
  // The holder type pybind11 knows; the object is never changed through it.
  return std::const_pointer_cast<mmp::BlockAbstraction>(mmp::block_abstraction_of(grid, p, held));
}

}  // namespace

using CellCostsClass = py::class_<mmp::CellCosts, std::shared_ptr<mmp::CellCosts>>;
using GridClass = py::class_<mmp::Grid>;

void declare_grid(py::module_& m) {
  CellCostsClass(m, "CellCosts", "Travel costs of one map's cells (made for a Grid; float32, inf = blocked).");
  GridClass(m, "Grid", "Occupancy grid; cell (x, y), x the column, y the row.");
}

void bind_grid(py::module_& m) {
  declared<CellCostsClass>(m, "CellCosts")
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

  declared<GridClass>(m, "Grid")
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
           py::arg("rep_clearance") = 0, py::arg("costs") = nullptr,
           "The (block, component) abstraction of this map, built on the first call for these parameters and "
           "kept with the grid for every later one (rebuilt if the cells changed since). costs: a CellCosts "
           "of this map, whose blocked (inf) cells are walls too: the cells a robot can enter.")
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
}

}  // namespace mmp_bindings
