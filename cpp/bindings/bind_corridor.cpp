// mmp_astar._core: the block corridor (BlockLabels, BlockAbstraction, the
// corridor searcher, the corridor constants and the abstraction's memory guard).
#include "bind.hpp"
#include "convert.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "mmp/block_abstraction.hpp"
#include "mmp/block_labels.hpp"
#include "mmp/coarse_route.hpp"
#include "mmp/corridor_search.hpp"
#include "mmp/method_defaults.hpp"

namespace mmp_bindings {

namespace {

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

}  // namespace

using BlockLabelsClass = py::class_<mmp::BlockLabels, std::shared_ptr<mmp::BlockLabels>>;
using BlockAbstractionClass = py::class_<mmp::BlockAbstraction, std::shared_ptr<mmp::BlockAbstraction>>;

void declare_block_abstraction(py::module_& m) {
  BlockLabelsClass(m, "BlockLabels",
                   "Per-cell block labels of one map (negative = no block), built once for many corridor searches.");
  BlockAbstractionClass(m, "BlockAbstraction",
                        "The (block, component) abstraction of one map: node labels, edges with portals, "
                        "representatives (docs/design.md section 8.5). Arrays are read-only views that keep it alive.");
}

void bind_block_abstraction(py::module_& m) {
  declared<BlockLabelsClass>(m, "BlockLabels")
      .def(py::init([](const py::array& labels) { return block_labels_from_array(labels); }), py::arg("labels"),
           "From a 2-D integer array [y, x].")
      .def_property_readonly("width", &mmp::BlockLabels::width)
      .def_property_readonly("height", &mmp::BlockLabels::height)
      .def_property_readonly("label_count", &mmp::BlockLabels::label_count, "The largest label + 1.");

  using Abstraction = mmp::BlockAbstraction;
  declared<BlockAbstractionClass>(m, "BlockAbstraction")
      .def(py::init([](const mmp::Grid& grid, std::int64_t block, const std::string& diagonal,
                       std::int64_t rep_clearance, const std::shared_ptr<mmp::CellCosts>& costs) {
             mmp::BlockAbstractionParams p;
             p.block = block;
             p.diagonal = mmp::parse_diagonal(diagonal);
             p.rep_clearance = rep_clearance;
             py::gil_scoped_release release;
             return std::make_shared<Abstraction>(grid, p, costs.get());
           }),
           py::arg("grid"), py::arg("block"), py::kw_only(), py::arg("diagonal") = "always",
           py::arg("rep_clearance") = 0, py::arg("costs") = nullptr,
           "Built now, outside the grid's cache; costs: a CellCosts whose blocked cells are walls too.")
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
      .def(
          "matches",
          [](const Abstraction& a, const mmp::Grid& grid, const std::shared_ptr<mmp::CellCosts>& costs) {
            return a.matches(grid, costs.get());
          },
          py::arg("grid"), py::arg("costs") = nullptr,
          "Whether it was built from cells blocked exactly where the grid's are (or the costs block them).")
      .def("__repr__", [](const Abstraction& a) {
        return "<BlockAbstraction " + std::to_string(a.width()) + " x " + std::to_string(a.height()) + " block " +
               std::to_string(a.params().block) + ": " + std::to_string(a.node_count()) + " nodes, " +
               std::to_string(a.edge_count()) + " edges>";
      });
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

void bind_corridor_functions(py::module_& m) {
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
}

}  // namespace mmp_bindings
