// The parts of mmp_astar._core, each binding its share of the module. The
// module (core_module.cpp) calls them in this order: a type is registered
// before any function whose signature names it (else its docstring shows the
// C++ name). Classes whose methods name each other (CellCosts and Grid, Grid
// and BlockAbstraction) are declared first, with their docstrings, and get
// their methods after.
#pragma once

#include <pybind11/pybind11.h>

namespace mmp_bindings {

// The class a declare_* function registered as `name`, to add methods to.
template <class Class>
Class declared(pybind11::module_& m, const char* name) {
  return pybind11::reinterpret_borrow<Class>(m.attr(name));
}

void declare_grid(pybind11::module_& m);               // bind_grid.cpp: the classes CellCosts, Grid
void declare_block_abstraction(pybind11::module_& m);  // bind_corridor.cpp: the classes BlockLabels, BlockAbstraction

void bind_grid(pybind11::module_& m);                // bind_grid.cpp: CellCosts, Grid
void bind_search_results(pybind11::module_& m);      // bind_search.cpp: TargetSwitch, SearchResult
void bind_block_abstraction(pybind11::module_& m);   // bind_corridor.cpp: BlockLabels, BlockAbstraction
void bind_searcher(pybind11::module_& m);            // bind_search.cpp: CancelToken, Searcher
void bind_corridor_search(pybind11::module_& m);     // bind_corridor.cpp: CorridorSearcher
void bind_search_functions(pybind11::module_& m);    // bind_search.cpp: search_grid, search_batch, modes, limits
void bind_corridor_functions(pybind11::module_& m);  // bind_corridor.cpp: corridor constants, memory guard
void bind_io(pybind11::module_& m);                  // bind_io.cpp: obstacles, scenes, loaders, costmaps

}  // namespace mmp_bindings
