// The map_server YAML of a ROS map, read with yaml-cpp, the parser ROS 1's
// map_server and Nav2's map_io read it with (docs/design.md section 4).
#include <yaml-cpp/anchor.h>
#include <yaml-cpp/emitterstyle.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "mmp/errors.hpp"
#include "mmp/io.hpp"
#include "mmp/limits.hpp"
#include "mmp/message_text.hpp"
#include "mmp/ros_map.hpp"

namespace mmp {

namespace {

[[noreturn]] void fail(const std::string& source, const std::string& what) { throw InputError(source + ": " + what); }

// YAML text is printable Unicode (YAML 1.2's c-printable: tab, line breaks
// and the printable characters). A file that is not UTF-8 is no map_server
// YAML (and its names could not become Python strings); a control character,
// and a line ended by CR alone, are refused here in one line, before
// yaml-cpp reads them its own way (a NUL as an escape, a lone CR as no break).
void check_text(const std::string& bytes, const std::string& source) {
  const std::size_t n = bytes.size();
  std::size_t i = 0, line = 1;
  while (i < n) {
    const unsigned char b0 = static_cast<unsigned char>(bytes[i]);
    std::size_t len = 1;
    char32_t cp = b0, min = 0;
    if (b0 >= 0x80) {
      if (b0 >= 0xC2 && b0 <= 0xDF) {
        len = 2, cp = b0 & 0x1F, min = 0x80;
      } else if (b0 >= 0xE0 && b0 <= 0xEF) {
        len = 3, cp = b0 & 0x0F, min = 0x800;
      } else if (b0 >= 0xF0 && b0 <= 0xF4) {
        len = 4, cp = b0 & 0x07, min = 0x10000;
      } else {
        fail(source, "not a text file");  // a continuation byte first, C0/C1 (overlong), or F5..FF
      }
      if (n - i < len) fail(source, "not a text file");
      for (std::size_t k = 1; k < len; ++k) {
        const unsigned char b = static_cast<unsigned char>(bytes[i + k]);
        if ((b & 0xC0) != 0x80) fail(source, "not a text file");
        cp = (cp << 6) | (b & 0x3F);
      }
      if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) fail(source, "not a text file");
    }
    const bool printable = cp == 0x09 || cp == 0x0A || cp == 0x0D || (cp >= 0x20 && cp <= 0x7E) || cp == 0x85 ||
                           (cp >= 0xA0 && cp <= 0xD7FF) || (cp >= 0xE000 && cp <= 0xFFFD) || cp >= 0x10000;
    if (!printable) {
      char code[16];
      std::snprintf(code, sizeof code, "U+%04X", static_cast<unsigned>(cp));
      fail(source,
           "line " + std::to_string(line) + " holds the control character " + code + " (YAML text is printable)");
    }
    if (cp == 0x0D && (i + 1 == n || bytes[i + 1] != '\n')) {
      // YAML counts a lone CR as a line break, yaml-cpp (and so map_server) does not
      fail(source, "line " + std::to_string(line) +
                       " ends with a lone CR: map_server's YAML parser (yaml-cpp) reads LF or CR LF line ends");
    }
    if (cp == 0x0A) ++line;
    i += len;
  }
}

// Watches the parser's events: stops it past limits::kMaxYamlDepth nested
// collections or limits::kMaxYamlNodes nodes (yaml-cpp reports a collection
// before it recurses into it, so the recursion never goes deeper than the
// limit, and nothing is built while counting), and refuses a key of a block
// mapping with no ':' after it, which yaml-cpp reads as a key without value
// (the YAML spec and other readers refuse "resolution :0.05"; read so, the
// map would silently take the default resolution).
class ShapeGuard final : public YAML::EventHandler {
 public:
  explicit ShapeGuard(const std::string& source) : source_(source) {}
  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& m, YAML::anchor_t) override {
    if (!frames_.empty() && frames_.back().block_map && frames_.back().items % 2 == 1 &&
        frames_.back().key_mark.pos == m.pos) {
      fail(source_, "line " + std::to_string(m.line + 1) + ": " + text::quoted(frames_.back().key) +
                        " has no ': ' after it (not 'key: value')");
    }
    node(m);
  }
  void OnAlias(const YAML::Mark& m, YAML::anchor_t) override { node(m); }
  void OnScalar(const YAML::Mark& m, const std::string&, YAML::anchor_t, const std::string& value) override {
    if (!frames_.empty() && frames_.back().block_map && frames_.back().items % 2 == 0) frames_.back().key = value;
    node(m);
  }
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    open(m, false);
  }
  void OnSequenceEnd() override { frames_.pop_back(); }
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value style) override {
    open(m, style == YAML::EmitterStyle::Block);
  }
  void OnMapEnd() override { frames_.pop_back(); }

 private:
  struct Frame {
    bool block_map = false;
    std::int64_t items = 0;  // nodes so far: in a mapping, even = a key comes next
    YAML::Mark key_mark;     // the last key's, in a block mapping
    std::string key;         // the last key, when a scalar
  };
  void node(const YAML::Mark& m) {
    if (++nodes_ > limits::kMaxYamlNodes) {
      fail(source_, "YAML document holds more than " + std::to_string(limits::kMaxYamlNodes) +
                        " nodes (a map_server YAML holds about twenty)");
    }
    if (frames_.empty()) return;
    Frame& f = frames_.back();
    if (f.block_map && f.items % 2 == 0) f.key_mark = m;
    ++f.items;
  }
  void open(const YAML::Mark& m, bool block_map) {
    node(m);
    if (static_cast<std::int64_t>(frames_.size()) >= limits::kMaxYamlDepth) {
      fail(source_, "YAML nested deeper than " + std::to_string(limits::kMaxYamlDepth) + " levels (line " +
                        std::to_string(m.line + 1) + ")");
    }
    frames_.push_back(Frame{block_map, 0, YAML::Mark(), std::string()});
  }
  const std::string& source_;
  std::int64_t nodes_ = 0;
  std::vector<Frame> frames_;
};

// The first document, as YAML::Load gives it, once its shape is known to be small.
YAML::Node load_bounded(const std::string& text, const std::string& source) {
  try {
    std::istringstream in(text);
    YAML::Parser parser(in);
    ShapeGuard guard(source);
    if (!parser.HandleNextDocument(guard)) return YAML::Node();  // no document: an empty file
    // map_server reads the first document only; a second one (after "---",
    // or text outdented past the first line's keys) would be read by no one.
    if (parser.HandleNextDocument(guard)) fail(source, "holds more than one YAML document (a map_server YAML is one)");
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    std::string where;
    if (!e.mark.is_null()) {
      where = " (line " + std::to_string(e.mark.line + 1) + ", column " + std::to_string(e.mark.column + 1) + ")";
    }
    fail(source, "not valid YAML: " + e.msg + where);
  }
}

// A node as flow text for a message: scalars as written, collections in
// [..] and {..}; it stops once `budget` characters are out, so an alias
// repeated many times costs no more than a short value.
void flow_text(const YAML::Node& n, std::string& out, std::size_t budget) {
  if (out.size() > budget) return;
  if (n.IsScalar()) {
    out += n.Scalar();
  } else if (n.IsSequence() || n.IsMap()) {
    out += n.IsSequence() ? "[" : "{";
    bool first = true;
    for (const auto& item : n) {
      if (out.size() > budget) break;
      if (!first) out += ", ";
      first = false;
      if (n.IsSequence()) {
        flow_text(item, out, budget);
      } else {
        flow_text(item.first, out, budget);
        out += ": ";
        flow_text(item.second, out, budget);
      }
    }
    out += n.IsSequence() ? "]" : "}";
  }  // null: nothing, as the file wrote nothing (or ~)
}

std::string shown(const YAML::Node& n) {
  std::string out;
  flow_text(n, out, 64);
  return text::quoted(out);
}

std::string ascii_lower(std::string s) {
  for (char& c : s) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return s;
}

// The top level's keys that are names (a key that is a list or a map names
// nothing map_server reads); a name given twice is refused, since YAML keys
// are unique and yaml-cpp and other readers would keep different ones.
std::map<std::string, YAML::Node> keys_of(const YAML::Node& root, const std::string& source) {
  std::map<std::string, YAML::Node> keys;
  if (root.IsNull()) return keys;  // an empty file: no keys
  if (!root.IsMap()) {
    fail(source, std::string("not a map_server YAML: the document is a ") +
                     (root.IsSequence() ? "list" : "single value") + ", not keys with values");
  }
  for (const auto& kv : root) {
    if (!kv.first.IsScalar()) continue;
    const std::string name = kv.first.Scalar();
    if (!keys.emplace(name, kv.second).second) fail(source, "key " + text::quoted(name) + " is given twice");
  }
  return keys;
}

// map_server reads every number with yaml-cpp's conversion (a C-locale
// decimal, or .inf / .nan); the checks here are the loader's own.
bool to_double(const YAML::Node& n, double& out) { return YAML::convert<double>::decode(n, out); }

Eigen::Vector3d parse_origin(const YAML::Node& n, const std::string& source) {
  Eigen::Vector3d v;
  bool ok = n.IsSequence() && n.size() == 3;
  for (int i = 0; ok && i < 3; ++i) ok = to_double(n[i], v[i]) && std::isfinite(v[i]);
  if (!ok) fail(source, "origin must be [x, y, yaw] (three finite numbers), got " + shown(n));
  if (v[2] != 0) fail(source, "origin yaw " + text::format_g(v[2]) + " is not supported: rotate the map image");
  return v;
}

// Nav2 reads negate as an integer, else as a YAML boolean (true/false,
// yes/no, on/off, y/n); the loader takes 0 and 1 of the integers.
bool parse_negate(const YAML::Node& n, const std::string& source) {
  int i = 0;
  bool b = false;
  if (YAML::convert<int>::decode(n, i)) {
    if (i == 0 || i == 1) return i == 1;
  } else if (YAML::convert<bool>::decode(n, b)) {
    return b;
  }
  fail(source, "negate must be 0 or 1 (or true/false), got " + shown(n));
}

}  // namespace

RosMapInfo parse_ros_map_yaml(const std::string& text, const std::string& source) {
  check_text(text, source);
  const YAML::Node root = load_bounded(text, source);
  const std::map<std::string, YAML::Node> keys = keys_of(root, source);
  const auto get = [&](const std::string& key) -> const YAML::Node* {
    const auto it = keys.find(key);
    return it == keys.end() ? nullptr : &it->second;
  };
  RosMapInfo info;
  const YAML::Node* image = get("image");
  if (image == nullptr) fail(source, "missing key 'image'");
  if (!image->IsScalar() || image->Scalar().empty()) fail(source, "image must name a file, got " + shown(*image));
  // The system ends a file name at a NUL: the name read would not be the one written.
  if (image->Scalar().find('\0') != std::string::npos) fail(source, "image name holds a NUL byte");
  info.image = image->Scalar();
  const auto number = [&](const std::string& key, double fallback) {
    const YAML::Node* n = get(key);
    double v = fallback;
    if (n != nullptr && !to_double(*n, v)) fail(source, key + " must be a number");
    return v;
  };
  info.occupied_thresh = number("occupied_thresh", 0.65);
  info.free_thresh = number("free_thresh", 0.196);
  if (const YAML::Node* negate = get("negate")) info.negate = parse_negate(*negate, source);
  if (!(0 <= info.free_thresh && info.free_thresh <= info.occupied_thresh && info.occupied_thresh <= 1)) {
    fail(source, "need 0 <= free_thresh <= occupied_thresh <= 1");
  }
  if (const YAML::Node* mode = get("mode")) {
    const std::string m = mode->IsScalar() ? ascii_lower(mode->Scalar()) : std::string();
    if (m == "trinary") {
      info.mode = RosMode::Trinary;
    } else if (m == "scale") {
      info.mode = RosMode::Scale;
    } else if (m == "raw") {
      info.mode = RosMode::Raw;
    } else {
      fail(source, "mode must be one of trinary, scale, raw, got " + shown(*mode));
    }
  }
  if (info.mode == RosMode::Raw && info.negate) {
    // ROS 1 map_server negates raw values, Nav2's map_io does not: no one reading is right.
    fail(source, "negate with mode raw is not supported (ROS 1 and Nav2 read it differently)");
  }
  info.resolution = number("resolution", 1.0);
  info.has_resolution = get("resolution") != nullptr;
  if (!(std::isfinite(info.resolution) && info.resolution > 0)) {
    fail(source, "resolution must be a finite number > 0, got " + shown(*get("resolution")));  // set: 1 is valid
  }
  if (const YAML::Node* origin = get("origin")) info.origin = parse_origin(*origin, source);
  return info;
}

RosMapInfo read_ros_map_yaml(const std::string& path) {
  return parse_ros_map_yaml(read_file(path, limits::kMaxYamlBytes), path);
}

}  // namespace mmp
