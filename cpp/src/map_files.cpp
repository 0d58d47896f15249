// Reading a map file and loading it with its format's loader (map_files.hpp).
#include "mmp/map_files.hpp"

#include <sys/stat.h>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>

#include "mmp/dataset_json.hpp"
#include "mmp/loader_text.hpp"
#include "mmp/message_text.hpp"
#include "mmp/movingai.hpp"

namespace mmp {

using loader::base_name;
using loader::fail;

namespace {

std::string dir_name(const std::string& path) {
  const auto slash = path.find_last_of("/\\");
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

std::string lower_extension(const std::string& path) {
  const std::string base = base_name(path);
  const auto dot = base.find_last_of('.');
  if (dot == std::string::npos) return "";
  std::string ext = base.substr(dot);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace

std::string read_file(const std::string& path, std::int64_t max_bytes) {
  // A name cut at a NUL would open another file (the C API ends names there);
  // quoted, so that the message itself holds no NUL.
  if (path.find('\0') != std::string::npos) fail(text::quoted(path, 4096), "the file name holds a NUL byte");
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) fail(path, std::string("cannot read file (") + std::strerror(errno) + ")");
  if (S_ISDIR(st.st_mode)) fail(path, "is a directory, not a map file");
  if (!S_ISREG(st.st_mode)) fail(path, "not a regular file");
  const std::string too_large = "file is larger than the limit of " + std::to_string(max_bytes) + " bytes";
  if (st.st_size > max_bytes) fail(path, too_large);  // before anything is read
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, std::string("cannot read file (") + std::strerror(errno) + ")");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) fail(path, "cannot read file");
  if (size > max_bytes) fail(path, too_large);  // it grew since stat
  in.seekg(0, std::ios::beg);
  std::string text(static_cast<std::size_t>(size), '\0');
  in.read(text.data(), size);
  if (!in) fail(path, "cannot read file");
  return text;
}

std::vector<Scene> load_maps(const std::string& path, Compat compat, UnknownRule unknown) {
  if (path.find('\0') != std::string::npos) fail(text::quoted(path, 4096), "the file name holds a NUL byte");
  const std::string ext = lower_extension(path);
  if (ext == ".yaml" || ext == ".yml") {
    std::vector<Scene> one;
    one.push_back(load_ros_map(path, unknown));
    one.back().compat = compat;  // no barriers: the mode is only recorded
    return one;
  }
  if (ext == ".json") return parse_json_maps(read_file(path), path, compat);
  if (ext == ".map") {
    std::vector<Scene> one;
    one.push_back(parse_movingai_map(read_file(path), path));
    one.back().compat = compat;  // no barriers: the mode changes nothing but is recorded
    return one;
  }
  if (ext == ".scen") {
    const ScenarioFile scen = parse_movingai_scen(read_file(path), path);
    if (scen.map_name.empty()) fail(path, "scenario file has no entries");
    const std::string map_path = dir_name(path) + "/" + base_name(scen.map_name);
    Scene scene = parse_movingai_map(read_file(map_path), map_path);
    if (scene.grid.width() != scen.map_width || scene.grid.height() != scen.map_height) {
      fail(path, "scenario is for a " + std::to_string(scen.map_width) + " x " + std::to_string(scen.map_height) +
                     " map but " + map_path + " is " + std::to_string(scene.grid.width()) + " x " +
                     std::to_string(scene.grid.height()));
    }
    scene.queries = scen.queries;
    scene.compat = compat;
    std::vector<Scene> one;
    one.push_back(std::move(scene));
    return one;
  }
  fail(path, "unsupported map format '" + ext +
                 "' (the core reads .json, .map, .scen and ROS .yaml/.yml; images load from Python)");
}

Diagonal format_diagonal(const std::string& format) {
  if (format == "movingai" || format == "ros" || format == "image") return Diagonal::NoCornerCut;
  return Diagonal::Always;
}

}  // namespace mmp
