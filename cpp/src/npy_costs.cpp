#include "mmp/npy_costs.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <optional>

#include "mmp/errors.hpp"
#include "mmp/io.hpp"
#include "mmp/limits.hpp"
#include "mmp/message_text.hpp"

namespace mmp {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw InputError(path + ": " + what); }

// The header dict's values: a string, True/False, or a tuple of integers.
struct Value {
  enum Kind { String, Bool, Tuple } kind = String;
  std::string text;
  bool flag = false;
  std::vector<std::int64_t> numbers;
};

class HeaderParser {
 public:
  HeaderParser(const std::string& h, const std::string& path) : h_(h), path_(path) {}

  std::map<std::string, Value> dict() {
    std::map<std::string, Value> out;
    expect('{');
    while (true) {
      skip();
      if (peek() == '}') break;
      const std::string key = string();
      skip();
      expect(':');
      skip();
      if (!out.emplace(key, value()).second) bad("names '" + key + "' twice");
      skip();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      if (peek() != '}') bad("is not a dict literal");
    }
    ++pos_;
    skip();
    if (pos_ != h_.size()) bad("has text after its dict");
    return out;
  }

 private:
  [[noreturn]] void bad(const std::string& what) { fail(path_, "the .npy header " + what); }
  char peek() const { return pos_ < h_.size() ? h_[pos_] : '\0'; }
  void skip() {
    while (pos_ < h_.size() && (h_[pos_] == ' ' || h_[pos_] == '\t' || h_[pos_] == '\n' || h_[pos_] == '\r')) ++pos_;
  }
  void expect(char c) {
    skip();
    if (peek() != c) bad("is not a dict literal");
    ++pos_;
  }
  std::string string() {
    const char q = peek();
    if (q != '\'' && q != '"') bad("is not a dict literal of quoted keys");
    const std::size_t end = h_.find(q, pos_ + 1);
    if (end == std::string::npos) bad("has an unterminated string");
    std::string s = h_.substr(pos_ + 1, end - pos_ - 1);
    if (s.find('\\') != std::string::npos) bad("has an escape in a string");
    pos_ = end + 1;
    return s;
  }
  std::int64_t integer() {
    const std::size_t start = pos_;
    std::int64_t v = 0;
    while (pos_ < h_.size() && h_[pos_] >= '0' && h_[pos_] <= '9' && pos_ - start < 12) v = v * 10 + (h_[pos_++] - '0');
    if (pos_ == start || (pos_ < h_.size() && h_[pos_] >= '0' && h_[pos_] <= '9')) bad("has a shape that is not sizes");
    return v;
  }
  Value value() {
    Value v;
    if (peek() == '\'' || peek() == '"') {
      v.text = string();
      return v;
    }
    for (const auto& [word, flag] : {std::pair{"True", true}, std::pair{"False", false}}) {
      if (h_.compare(pos_, std::strlen(word), word) == 0) {
        pos_ += std::strlen(word);
        v.kind = Value::Bool;
        v.flag = flag;
        return v;
      }
    }
    if (peek() != '(') bad("has a value that is not a string, True, False or a tuple");
    ++pos_;
    v.kind = Value::Tuple;
    while (true) {
      skip();
      if (peek() == ')') break;
      v.numbers.push_back(integer());
      skip();
      if (peek() == ',') {
        ++pos_;
      } else if (peek() != ')') {
        bad("has a shape that is not a tuple of sizes");
      }
      if (v.numbers.size() > 32) bad("has a shape of more than 32 dimensions");
    }
    ++pos_;
    return v;
  }

  const std::string& h_;
  const std::string& path_;
  std::size_t pos_ = 0;
};

std::uint32_t little(const unsigned char* p, int n) {
  std::uint32_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = v << 8 | p[i];
  return v;
}

template <class T>
T load(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));  // little-endian hosts only (checked below)
  return v;
}

bool host_is_little_endian() {
  const std::uint16_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

}  // namespace

std::vector<float> read_npy_costs(const std::string& path, std::int32_t width, std::int32_t height) {
  return parse_npy_costs(read_file(path, limits::kMaxFileBytes), path, width, height);
}

std::vector<float> parse_npy_costs(const std::string& bytes, const std::string& path, std::int32_t width,
                                   std::int32_t height) {
  if (width <= 0 || height <= 0) fail(path, "the map is empty");
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0) fail(path, "is not a .npy file (no NUMPY magic)");
  const int major = b[6];
  if (major < 1 || major > 3) fail(path, "is a .npy of format version " + std::to_string(major) + " (1 to 3 are read)");
  const int len_bytes = major == 1 ? 2 : 4;
  if (bytes.size() < static_cast<std::size_t>(8 + len_bytes)) fail(path, "the .npy header ends early");
  const std::size_t header_len = little(b + 8, len_bytes);
  const std::size_t data_at = 8 + static_cast<std::size_t>(len_bytes) + header_len;
  if (header_len > kMaxNpyHeader)
    fail(path, "the .npy header is longer than " + std::to_string(kMaxNpyHeader) + " bytes");
  if (data_at > bytes.size()) fail(path, "the .npy header ends early");
  const std::string header = bytes.substr(8 + len_bytes, header_len);
  std::map<std::string, Value> d = HeaderParser(header, path).dict();
  for (const char* key : {"descr", "fortran_order", "shape"}) {
    if (d.count(key) == 0) fail(path, std::string("the .npy header has no '") + key + "'");
  }
  if (d.size() != 3) fail(path, "the .npy header has keys besides descr, fortran_order and shape");
  const Value& descr = d["descr"];
  const Value& fortran = d["fortran_order"];
  const Value& shape = d["shape"];
  if (descr.kind != Value::String) fail(path, "the .npy descr is not a dtype string");
  std::size_t item = 0;
  const std::string& t = descr.text;
  if (t.size() == 3 && (t[0] == '<' || t[0] == '=' || t[0] == '|') && t[1] == 'f' && (t[2] == '4' || t[2] == '8')) {
    item = t[2] == '4' ? 4 : 8;
  }
  if (item == 0)
    fail(path,
         "a .npy of travel costs holds little-endian float32 or float64 ('<f4', '<f8'), this one " + text::quoted(t));
  if (!host_is_little_endian()) fail(path, "a .npy is read on little-endian hosts only");
  if (fortran.kind != Value::Bool || fortran.flag) {
    fail(path, "a Fortran-ordered .npy is not read; save it C-ordered");
  }
  if (shape.kind != Value::Tuple) fail(path, "the .npy shape is not a tuple");
  if (shape.numbers.size() != 2 || shape.numbers[0] != height || shape.numbers[1] != width) {
    std::string got;
    for (auto it = shape.numbers.rbegin(); it != shape.numbers.rend(); ++it) {
      got += (got.empty() ? "" : " x ") + std::to_string(*it);
    }
    fail(path, "the costs are " + (got.empty() ? std::string("a scalar") : got + " cells") + ", the map is " +
                   std::to_string(width) + " x " + std::to_string(height));
  }
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if ((bytes.size() - data_at) / item < n) fail(path, "the .npy data ends early");
  std::vector<float> out(n);
  const unsigned char* p = b + data_at;
  for (std::size_t i = 0; i < n; ++i) {
    const double c = item == 4 ? static_cast<double>(load<float>(p + 4 * i)) : load<double>(p + 8 * i);
    const auto f = static_cast<float>(c);
    if (!(c >= 1.0) || (std::isfinite(c) && !std::isfinite(f))) {
      const std::string x = std::to_string(i % static_cast<std::size_t>(width));
      const std::string y = std::to_string(i / static_cast<std::size_t>(width));
      const std::string v = std::isnan(c) ? std::string("nan") : text::format_value(c);
      fail(path,
           "cell (" + x + ", " + y + ") costs " + v +
               (c >= 1.0 ? ", beyond float32 (inf blocks a cell)" : ": a cost is a number >= 1 (inf blocks a cell)"));
    }
    out[i] = f;
  }
  return out;
}

}  // namespace mmp
