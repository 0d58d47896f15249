#include "mmp/map_frame.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <string>

#include "mmp/errors.hpp"
#include "mmp/message_text.hpp"

namespace mmp {

using text::format_g;

Eigen::Vector2d MapFrame::to_world(const Cell& cell, const std::string& map_name) const {
  if (!(cell.x() >= 0 && cell.x() < width && cell.y() >= 0 && cell.y() < height)) {
    throw InputError("cell (" + std::to_string(cell.x()) + ", " + std::to_string(cell.y()) + ") is outside the " +
                     std::to_string(width) + " x " + std::to_string(height) + " map " + map_name);
  }
  // Written term by term as maps.py computes it, so both give the same doubles.
  const double x = origin.x() + (static_cast<double>(cell.x()) + 0.5) * resolution;
  const double y = origin.y() + (static_cast<double>(height - 1 - cell.y()) + 0.5) * resolution;
  return Eigen::Vector2d(x, y);
}

namespace {

// A double as the shortest decimal that reads back as it (Python's repr):
// value = mantissa * 10^exponent, trailing zeros stripped.
struct Decimal {
  std::int64_t mantissa = 0;
  int exponent = 0;
  int digits = 0;  // of |mantissa|; 0 for zero
};

Decimal shortest_decimal(double v) {
  char buf[64];
  // Scientific: the fewest significant digits, nearest to v (fixed notation may pad with other digits).
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::scientific);
  Decimal d;
  const char* p = buf;
  const bool negative = *p == '-';
  if (negative) ++p;
  int fraction = 0;
  bool after_point = false;
  for (; p < r.ptr && *p != 'e'; ++p) {
    if (*p == '.') {
      after_point = true;
      continue;
    }
    d.mantissa = d.mantissa * 10 + (*p - '0');  // at most 17 digits
    if (after_point) ++fraction;
  }
  int exp = 0;
  bool exp_negative = false;
  for (++p; p < r.ptr; ++p) {
    if (*p == '-' || *p == '+') {
      exp_negative = *p == '-';
    } else {
      exp = exp * 10 + (*p - '0');
    }
  }
  d.exponent = (exp_negative ? -exp : exp) - fraction;
  if (d.mantissa == 0) return Decimal{};
  while (d.mantissa % 10 == 0) {
    d.mantissa /= 10;
    ++d.exponent;
  }
  for (std::int64_t m = d.mantissa; m != 0; m /= 10) ++d.digits;
  if (negative) d.mantissa = -d.mantissa;
  return d;
}

// floor((w - o) / r) for r > 0, computed exactly on the shortest decimals of
// the three doubles when each fits 18 digits at their common scale (an
// int64); nullopt otherwise. world_frame.py `world_floor` is the same rule.
std::optional<std::int64_t> exact_floor(double w, double o, double r) {
  const Decimal d[3] = {shortest_decimal(w), shortest_decimal(o), shortest_decimal(r)};
  int scale = 0;
  bool any = false;
  for (const Decimal& x : d) {
    if (x.digits == 0) continue;
    scale = any ? std::min(scale, x.exponent) : x.exponent;
    any = true;
  }
  std::int64_t scaled[3];
  for (int i = 0; i < 3; ++i) {
    if (d[i].digits == 0) {
      scaled[i] = 0;
      continue;
    }
    const int shift = d[i].exponent - scale;
    if (d[i].digits + shift > 18) return std::nullopt;
    scaled[i] = d[i].mantissa;
    for (int k = 0; k < shift; ++k) scaled[i] *= 10;
  }
  const std::int64_t num = scaled[0] - scaled[1], den = scaled[2];  // |num| < 2e18, den > 0
  std::int64_t q = num / den;
  if (num % den != 0 && num < 0) --q;
  return q;
}

// The cell index along one axis: exact where exact_floor applies, else the
// double quotient (compared as a double: past the int range, inf or NaN is
// outside, never converted).
double axis_floor(double w, double o, double r) {
  if (std::isfinite(w)) {
    if (const std::optional<std::int64_t> q = exact_floor(w, o, r)) return static_cast<double>(*q);
  }
  return std::floor((w - o) / r);
}

// A decimal number of the command line: ASCII whitespace around it, a sign,
// digits with single '_' between them, a fraction, an exponent (the numbers
// Python's float() reads, less inf and nan, which are refused as not finite
// anyway); nullopt for anything else.
std::optional<double> decimal_number(const std::string& text) {
  const auto space = [](char c) {
    return c == ' ' || (c >= '\t' && c <= '\r') || (c >= '\x1c' && c <= '\x1f');
  };
  const auto digit = [](char c) {
    return c >= '0' && c <= '9';
  };
  std::size_t i = 0, end = text.size();
  while (i < end && space(text[i])) ++i;
  while (end > i && space(text[end - 1])) --end;
  std::string clean;
  // digits, with single underscores between them, appended without them
  const auto digits = [&]() {
    if (i >= end || !digit(text[i])) return false;
    clean.push_back(text[i++]);
    while (i < end && (digit(text[i]) || (text[i] == '_' && i + 1 < end && digit(text[i + 1])))) {
      if (text[i] != '_') clean.push_back(text[i]);
      ++i;
    }
    return true;
  };
  if (i < end && (text[i] == '+' || text[i] == '-')) clean.push_back(text[i++]);
  const bool whole = digits();
  bool fraction = false;
  if (i < end && text[i] == '.') {
    clean.push_back(text[i++]);
    fraction = digits();
  }
  if (!whole && !fraction) return std::nullopt;
  if (i < end && (text[i] == 'e' || text[i] == 'E')) {
    clean.push_back(text[i++]);
    if (i < end && (text[i] == '+' || text[i] == '-')) clean.push_back(text[i++]);
    if (!digits()) return std::nullopt;
  }
  if (i != end) return std::nullopt;
  // Only [sign]digits[.digits][e[sign]digits] reaches strtod: no hex, no
  // locale letters; out of range it gives +-HUGE_VAL (refused) or 0.
  return std::strtod(clean.c_str(), nullptr);
}

}  // namespace

Eigen::Vector2d parse_world_point(const std::string& text, const std::string& flag) {
  const std::size_t comma = text.find(',');
  std::optional<double> x, y;
  if (comma != std::string::npos && text.find(',', comma + 1) == std::string::npos) {
    x = decimal_number(text.substr(0, comma));
    y = decimal_number(text.substr(comma + 1));
  }
  if (!(x && y && std::isfinite(*x) && std::isfinite(*y))) {
    throw InputError(flag + " " + text::quoted(text) + " is not X,Y in metres (two finite numbers)");
  }
  return Eigen::Vector2d(*x, *y);
}

Cell MapFrame::to_cell(const Eigen::Vector2d& point, const std::string& map_name) const {
  const double col = axis_floor(point.x(), origin.x(), resolution);
  const double up = axis_floor(point.y(), origin.y(), resolution);
  if (!(col >= 0 && col < width && up >= 0 && up < height)) {
    const double x1 = origin.x() + width * resolution, y1 = origin.y() + height * resolution;
    throw InputError("world point (" + format_g(point.x()) + ", " + format_g(point.y()) + ") m is outside the map " +
                     map_name + " (x in [" + format_g(origin.x()) + ", " + format_g(x1) + "), y in [" +
                     format_g(origin.y()) + ", " + format_g(y1) + "))");
  }
  return Cell(static_cast<std::int32_t>(col), height - 1 - static_cast<std::int32_t>(up));
}

}  // namespace mmp
