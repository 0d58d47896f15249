// mmp_astar._core: irregular obstacles, scenes, the map loaders and
// parsers, the compat rules, inflation and the costmap and costs readers.
#include "bind.hpp"
#include "convert.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "mmp/compat.hpp"
#include "mmp/costmap_file.hpp"
#include "mmp/inflation.hpp"
#include "mmp/io.hpp"
#include "mmp/limits.hpp"
#include "mmp/map_frame.hpp"
#include "mmp/npy_costs.hpp"
#include "mmp/obstacles.hpp"
#include "mmp/pgm.hpp"
#include "mmp/ros_map.hpp"

namespace mmp_bindings {

namespace {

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

const char* mode_name(mmp::RosMode m) {
  return m == mmp::RosMode::Raw ? "raw" : m == mmp::RosMode::Scale ? "scale" : "trinary";
}

py::list barrier_list(const std::vector<mmp::Barrier>& bs) {
  py::list out;
  for (const auto& b : bs) out.append(py::make_tuple(b.line, b.from, b.to));
  return out;
}

}  // namespace

void bind_io(py::module_& m) {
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

  py::class_<mmp::RosMapInfo>(m, "RosMapInfo")
      .def_readonly("image", &mmp::RosMapInfo::image)
      .def_readonly("resolution", &mmp::RosMapInfo::resolution)
      .def_readonly("has_resolution", &mmp::RosMapInfo::has_resolution)
      .def_property_readonly("origin",
                             [](const mmp::RosMapInfo& i) {
                               if (!i.origin) return py::object(py::none());
                               return py::object(py::make_tuple(i.origin->x(), i.origin->y(), i.origin->z()));
                             })
      .def_readonly("negate", &mmp::RosMapInfo::negate)
      .def_readonly("occupied_thresh", &mmp::RosMapInfo::occupied_thresh)
      .def_readonly("free_thresh", &mmp::RosMapInfo::free_thresh)
      .def_property_readonly("mode", [](const mmp::RosMapInfo& i) { return std::string(mode_name(i.mode)); });
  m.def(
      "read_ros_map_yaml",
      [](const std::string& path) {
        py::gil_scoped_release release;
        return mmp::read_ros_map_yaml(path);
      },
      py::arg("path"),
      "A ROS map_server YAML's keys, read with yaml-cpp and checked (mmp/ros_map.hpp); InputError naming the file.");
  m.def(
      "read_pgm_gray",
      [](const std::string& path) {
        mmp::GrayImage img;
        {
          py::gil_scoped_release release;
          img = mmp::read_pgm(path);
        }
        py::array_t<double> out({static_cast<py::ssize_t>(img.height), static_cast<py::ssize_t>(img.width)});
        double* o = out.mutable_data();
        for (std::size_t i = 0; i < img.values.size(); ++i) o[i] = img.gray(i);
        return out;
      },
      py::arg("path"), "A PGM image's gray levels on the 0..255 scale (float64 [y, x]; value / 257 above 8 bits).");
  m.def(
      "ros_cells",
      [](const py::array_t<double, py::array::c_style | py::array::forcecast>& gray, const mmp::RosMapInfo& info) {
        py::array_t<std::uint8_t> out(std::vector<py::ssize_t>(gray.shape(), gray.shape() + gray.ndim()));
        const double* g = gray.data();
        std::uint8_t* o = out.mutable_data();
        for (py::ssize_t i = 0; i < gray.size(); ++i)
          o[i] = static_cast<std::uint8_t>(mmp::classify_ros_pixel(g[i], info));
        return out;
      },
      py::arg("gray"), py::arg("info"),
      "Each gray level (0..255 scale) as map_server classifies it under the YAML's rule: 0 free, 1 occupied, 2 "
      "unknown.");
  m.def("check_world_extent", &mmp::check_world_extent, py::arg("info"), py::arg("width"), py::arg("height"),
        py::arg("source"), "InputError unless the map's far corner, origin + size x resolution, is finite metres.");
  m.def(
      "parse_world_point",
      [](const std::string& text, const std::string& what) {
        const Eigen::Vector2d p = mmp::parse_world_point(text, what);
        return py::make_tuple(p.x(), p.y());
      },
      py::arg("text"), py::arg("what"),
      "\"X,Y\" in metres -> (x, y): two finite decimal numbers; InputError naming `what` otherwise.");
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
      "load_maps composes ROS maps from read_ros_map_yaml and the image (PNG too); this is mmp_plan's loader.");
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
      "check_inflation",
      [](double robot_radius, double inflation_radius, double cost_scaling_factor, double cost_travel_multiplier,
         double resolution) {
        mmp::check_inflation_options(
            {robot_radius, inflation_radius, cost_scaling_factor, cost_travel_multiplier, resolution});
      },
      py::arg("robot_radius"), py::arg("inflation_radius"), py::arg("cost_scaling_factor"),
      py::arg("cost_travel_multiplier"), py::arg("resolution") = 1.0,
      "inflate's checks of its parameters, with no map: InputError, one line, as inflate says it.");
  m.def(
      "read_costmap_pgm",
      [](const std::string& path) {
        mmp::CostmapValues c;
        {
          py::gil_scoped_release release;
          c = mmp::read_costmap_pgm(path);
        }
        py::array_t<std::uint8_t> out({static_cast<py::ssize_t>(c.height), static_cast<py::ssize_t>(c.width)});
        std::copy(c.values.begin(), c.values.end(), out.mutable_data());
        return out;
      },
      py::arg("path"), "A saved costmap's 0..255 values (uint8 [y, x]) from an 8-bit PGM (mmp/costmap_file.hpp).");
  m.def(
      "costmap_travel_costs",
      [](const py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>& values,
         double cost_travel_multiplier, const std::string& unknown) {
        if (values.ndim() != 2) throw mmp::InputError("costmap values must be a 2-D uint8 array [y, x]");
        const mmp::UnknownRule u = mmp::parse_unknown_rule(unknown);
        mmp::check_map_size(values.shape(1), values.shape(0));
        mmp::CostmapValues c;
        c.width = static_cast<std::int32_t>(values.shape(1));
        c.height = static_cast<std::int32_t>(values.shape(0));
        c.values.assign(values.data(), values.data() + values.size());
        const std::vector<float> costs = mmp::costmap_travel_costs(c, cost_travel_multiplier, u);
        py::array_t<float> out({values.shape(0), values.shape(1)});
        std::copy(costs.begin(), costs.end(), out.mutable_data());
        return out;
      },
      py::arg("values"), py::arg("cost_travel_multiplier"), py::arg("unknown") = "blocked",
      "Nav2 costmap values 0..255 as travel costs (float32 [y, x], inf = blocked; mmp/costmap_file.hpp).");
  m.def(
      "read_npy_costs",
      [](const std::string& path, std::int32_t width, std::int32_t height) {
        std::vector<float> costs;
        {
          py::gil_scoped_release release;
          costs = mmp::read_npy_costs(path, width, height);
        }
        py::array_t<float> out({static_cast<py::ssize_t>(height), static_cast<py::ssize_t>(width)});
        std::copy(costs.begin(), costs.end(), out.mutable_data());
        return out;
      },
      py::arg("path"), py::arg("width"), py::arg("height"),
      "A .npy of float travel costs for a W x H map (float32 [y, x]; mmp/npy_costs.hpp), as mmp_plan reads it.");
  m.def("costmap_value_meaning", &mmp::costmap_value_meaning, py::arg("value"),
        "What a costmap value means to Nav2: free, inflated, inscribed, lethal or unknown.");
  m.def(
      "make_circle",
      [](const std::pair<double, double>& c, double r, std::int32_t width, std::int32_t height) {
        return mmp::make_circle(Eigen::Vector2d(c.first, c.second), r, width, height);
      },
      py::arg("center"), py::arg("radius"), py::arg("width"), py::arg("height"));
}

}  // namespace mmp_bindings
