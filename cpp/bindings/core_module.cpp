// mmp_astar._core: a thin translation layer between Python and the C++ core.
// It converts arguments (NumPy arrays, (x, y) pairs, option keywords) and
// results, maps mmp::InputError to mmp_astar.errors.InputError, and releases
// the GIL while searching. No planning logic lives here.
// Each part of the module lives in a bind_*.cpp (bind.hpp), the conversions
// they share in convert.hpp.
#include <pybind11/pybind11.h>

#include <exception>
#include <string>

#include "bind.hpp"
#include "mmp/errors.hpp"

namespace py = pybind11;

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

  // In this order: a type is registered before the functions whose signatures
  // name it (bind.hpp).
  mmp_bindings::declare_grid(m);
  mmp_bindings::declare_block_abstraction(m);
  mmp_bindings::bind_grid(m);
  mmp_bindings::bind_search_results(m);
  mmp_bindings::bind_block_abstraction(m);
  mmp_bindings::bind_searcher(m);
  mmp_bindings::bind_corridor_search(m);
  mmp_bindings::bind_search_functions(m);
  mmp_bindings::bind_corridor_functions(m);
  mmp_bindings::bind_io(m);
}
