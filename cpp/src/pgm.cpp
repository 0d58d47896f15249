#include "mmp/pgm.hpp"

#include <cmath>
#include <optional>

#include "mmp/errors.hpp"
#include "mmp/io.hpp"
#include "mmp/limits.hpp"

namespace mmp {

namespace {

[[noreturn]] void fail(const std::string& source, const std::string& what) { throw InputError(source + ": " + what); }

bool is_space(unsigned char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\v' || c == '\f' || c == '\r'; }

constexpr std::size_t kMaxToken = 10;                 // Pillow's token limit, header and data
constexpr std::size_t kBlock = std::size_t{1} << 20;  // Pillow's ImageFile.SAFEBLOCK

// int(token) of Python on ASCII bytes: [+-]digit(_?digit)*.
std::optional<std::int64_t> python_int(const std::string& t) {
  std::size_t i = 0;
  bool negative = false;
  if (i < t.size() && (t[i] == '+' || t[i] == '-')) negative = t[i++] == '-';
  const auto digit = [&](std::size_t k) {
    return k < t.size() && t[k] >= '0' && t[k] <= '9';
  };
  if (!digit(i)) return std::nullopt;
  std::int64_t v = 0;  // at most 10 digits: no overflow
  while (i < t.size()) {
    if (digit(i)) {
      v = v * 10 + (t[i++] - '0');
    } else if (t[i] == '_' && digit(i + 1)) {
      ++i;
    } else {
      return std::nullopt;
    }
  }
  return negative ? -v : v;
}

// Pillow's PpmImageFile._read_token over the header.
std::string header_token(const std::string& b, std::size_t& pos, const std::string& source) {
  std::string token;
  while (token.size() <= kMaxToken) {
    if (pos >= b.size()) break;
    const unsigned char c = static_cast<unsigned char>(b[pos++]);
    if (is_space(c)) {
      if (token.empty()) continue;
      break;
    }
    if (c == '#') {  // to the next \r or \n (consumed) or the end
      while (pos < b.size() && b[pos] != '\r' && b[pos] != '\n') ++pos;
      if (pos < b.size()) ++pos;
      continue;
    }
    token.push_back(static_cast<char>(c));
  }
  if (token.empty()) fail(source, "PGM header ends early");
  if (token.size() > kMaxToken) fail(source, "PGM header token is longer than 10 bytes");
  return token;
}

std::int64_t header_number(const std::string& b, std::size_t& pos, const std::string& source, const char* what) {
  const std::string token = header_token(b, pos, source);
  const std::optional<std::int64_t> v = python_int(token);
  if (!v) fail(source, std::string("PGM ") + what + " '" + token + "' is not an integer");
  return *v;
}

std::uint16_t scaled(std::int64_t v, std::int64_t maxval, double out_max) {
  // Python: round(value / maxval * out_max), half to even (nearbyint in the default rounding mode).
  const double r = std::nearbyint(static_cast<double>(v) / static_cast<double>(maxval) * out_max);
  return static_cast<std::uint16_t>(r < out_max ? r : out_max);
}

// Pillow's PpmPlainDecoder (_ignore_comments, _decode_blocks), block by block.
class PlainDecoder {
 public:
  PlainDecoder(const std::string& b, std::size_t pos, const std::string& source) : b_(b), pos_(pos), source_(source) {}

  void decode(std::int64_t maxval, double out_max, std::size_t total, std::vector<std::uint16_t>& out) {
    std::string half;
    while (out.size() != total) {
      std::string block = read_block();
      if (block.empty()) {
        if (half.empty()) break;
        block = " ";  // flush the half token
      }
      block = ignore_comments(std::move(block));
      if (!half.empty()) {
        block = half + block;
        half.clear();
      }
      std::vector<std::string> tokens = split(block);
      if (!block.empty() && !is_space(static_cast<unsigned char>(block.back()))) {
        half = tokens.back();
        tokens.pop_back();
        if (half.size() > kMaxToken) fail(source_, "PGM value token is longer than 10 bytes");
      }
      for (const std::string& t : tokens) {
        if (t.size() > kMaxToken) fail(source_, "PGM value token is longer than 10 bytes");
        const std::optional<std::int64_t> v = python_int(t);
        if (!v) fail(source_, "PGM value '" + t + "' is not an integer");
        if (*v < 0) fail(source_, "PGM value " + std::to_string(*v) + " is negative");
        if (*v > maxval) {
          fail(source_, "PGM value " + std::to_string(*v) + " is above maxval " + std::to_string(maxval));
        }
        out.push_back(scaled(*v, maxval, out_max));
        if (out.size() == total) break;
      }
    }
  }

 private:
  std::string read_block() {
    const std::size_t n = std::min(kBlock, b_.size() - pos_);
    std::string block = b_.substr(pos_, n);
    pos_ += n;
    return block;
  }

  static std::size_t comment_end(const std::string& block, std::size_t from) {
    const std::size_t a = block.find('\n', from), c = block.find('\r', from);
    return std::min(a, c);  // npos when neither
  }

  std::string ignore_comments(std::string block) {
    if (comment_spans_) {
      while (!block.empty()) {
        const std::size_t end = comment_end(block, 0);
        if (end != std::string::npos) {
          block = block.substr(end + 1);
          break;
        }
        block = read_block();
      }
    }
    comment_spans_ = false;
    while (true) {
      const std::size_t start = block.find('#');
      if (start == std::string::npos) break;
      const std::size_t end = comment_end(block, start);
      if (end != std::string::npos) {
        block = block.substr(0, start) + block.substr(end + 1);
      } else {
        block = block.substr(0, start);
        comment_spans_ = true;
        break;
      }
    }
    return block;
  }

  static std::vector<std::string> split(const std::string& block) {
    std::vector<std::string> out;
    std::size_t i = 0;
    while (i < block.size()) {
      while (i < block.size() && is_space(static_cast<unsigned char>(block[i]))) ++i;
      const std::size_t a = i;
      while (i < block.size() && !is_space(static_cast<unsigned char>(block[i]))) ++i;
      if (i > a) out.push_back(block.substr(a, i - a));
    }
    return out;
  }

  const std::string& b_;
  std::size_t pos_;
  const std::string& source_;
  bool comment_spans_ = false;
};

}  // namespace

GrayImage parse_pgm(const std::string& b, const std::string& source) {
  static const char kPng[] = "\x89PNG\r\n\x1a\n";
  const std::string refuse =
      "mmp_plan reads PGM images only (P2 or P5; no image library in the binary): `mmp plan` reads PNG and other "
      "formats";
  if (b.compare(0, 8, kPng, 8) == 0) fail(source, "is a PNG image; " + refuse);
  // Pillow's _read_magic: up to 6 bytes, ended by whitespace (consumed) or the end.
  std::size_t pos = 0;
  std::string magic;
  while (pos < b.size() && magic.size() < 6) {
    const unsigned char c = static_cast<unsigned char>(b[pos++]);
    if (is_space(c)) break;
    magic.push_back(static_cast<char>(c));
  }
  if (magic != "P2" && magic != "P5") fail(source, "is not a PGM image; " + refuse);
  const std::int64_t width = header_number(b, pos, source, "width");
  const std::int64_t height = header_number(b, pos, source, "height");
  if (width <= 0 || height <= 0) {
    fail(source, "PGM size " + std::to_string(width) + " x " + std::to_string(height) + " is not positive");
  }
  if (width > limits::kMaxSide || height > limits::kMaxSide || width * height > limits::kMaxCells) {
    fail(source, "image of " + std::to_string(width) + " x " + std::to_string(height) +
                     " pixels is over the map limits (" + std::to_string(limits::kMaxSide) + " per side, " +
                     std::to_string(limits::kMaxCells) + " cells)");
  }
  const std::int64_t maxval = header_number(b, pos, source, "maxval");
  if (maxval <= 0 || maxval >= 65536) fail(source, "PGM maxval " + std::to_string(maxval) + " is not in 1..65535");

  GrayImage img;
  img.width = static_cast<std::int32_t>(width);
  img.height = static_cast<std::int32_t>(height);
  img.maxval = maxval;
  img.deep = maxval > 255;
  const double out_max = img.deep ? 65535.0 : 255.0;
  const std::size_t total = static_cast<std::size_t>(width * height);
  const std::string truncated =
      "PGM data ends early (" + std::to_string(width) + " x " + std::to_string(height) + " pixels expected)";
  if (magic == "P2") {
    img.values.reserve(total);
    PlainDecoder(b, pos, source).decode(maxval, out_max, total, img.values);
    if (img.values.size() != total) fail(source, truncated);
    return img;
  }
  const std::size_t bytes_per = maxval < 256 ? 1 : 2;
  if ((b.size() - pos) / bytes_per < total) fail(source, truncated);
  img.values.resize(total);
  const unsigned char* p = reinterpret_cast<const unsigned char*>(b.data()) + pos;
  for (std::size_t i = 0; i < total; ++i) {
    const std::int64_t v = bytes_per == 1 ? p[i] : (std::int64_t{p[2 * i]} << 8 | p[2 * i + 1]);
    // maxval 255 and 65535 are copied as they are (Pillow's raw decoder).
    img.values[i] = (maxval == 255 || maxval == 65535) ? static_cast<std::uint16_t>(v) : scaled(v, maxval, out_max);
  }
  return img;
}

GrayImage read_pgm(const std::string& path) { return parse_pgm(read_file(path), path); }

}  // namespace mmp
