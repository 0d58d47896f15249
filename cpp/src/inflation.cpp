#include "mmp/inflation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include "mmp/errors.hpp"

namespace mmp {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void check_mask(const MaskView& m) {
  check_map_size(m.width, m.height);
  if (m.data == nullptr) throw InputError("occupancy mask has no data");
  if (m.row_stride < m.width) throw InputError("occupancy mask row stride is smaller than its width");
}

void check_resolution(double resolution) {
  if (!(resolution >= kMinResolution && resolution <= kMaxResolution)) {  // false for NaN too
    throw InputError("resolution must be a finite number of metres per cell in [" + number(kMinResolution) + ", " +
                     number(kMaxResolution) + "], got " + number(resolution));
  }
}

// The rule of inflation.hpp, with d in the radii's unit.
inline float cost_at(double d, const InflationOptions& o) {
  if (d <= o.robot_radius) return kInf;
  if (d > o.inflation_radius) return 1.0f;
  const double c = 252.0 * std::exp(-o.cost_scaling_factor * (d - o.robot_radius));
  return static_cast<float>(1.0 + o.cost_travel_multiplier * c / 252.0);
}

// First pass: out[y][x] = cells from (x, y) to the nearest blocked cell of
// column x (+inf if it has none), a sweep down then a sweep up, row by row so
// that both read and write memory in order. Values are integers <= 65535, so
// float32 holds them (and +1 on them) exactly.
void column_pass(const MaskView& m, float* out) {
  const std::int64_t w = m.width, h = m.height;
  for (std::int64_t y = 0; y < h; ++y) {
    const std::uint8_t* row = m.data + y * m.row_stride;
    float* o = out + y * w;
    if (y == 0) {
      for (std::int64_t x = 0; x < w; ++x) o[x] = row[x] != 0 ? 0.0f : kInf;
    } else {
      const float* above = o - w;
      for (std::int64_t x = 0; x < w; ++x) o[x] = row[x] != 0 ? 0.0f : above[x] + 1.0f;
    }
  }
  for (std::int64_t y = h - 2; y >= 0; --y) {
    float* o = out + y * w;
    const float* below = o + w;
    for (std::int64_t x = 0; x < w; ++x) o[x] = std::min(o[x], below[x] + 1.0f);
  }
}

// Second pass, per row: the squared distance at x is min over columns q of
// (x - q)^2 + g(q)^2, the lower envelope of one parabola per column that has
// a blocked cell (Felzenszwalb and Huttenlocher, "Distance Transforms of
// Sampled Functions", 2012). Parabola q is F(q) - 2 q x + x^2 with
// F(q) = g(q)^2 + q^2. Breakpoints are compared by cross multiplication and
// each segment's first integer x is an exact ceiling division, so nothing is
// rounded: with g, q < 65536 and W * H <= 2^27, F < 2^33 and every product
// < 2^50, well inside int64.
// emit(o, sq, w) writes the row from its squared distances, sq = nullptr
// when the row has no parabola (the map has no blocked cell).
template <class Emit>
void transform(const MaskView& m, float* out, Emit emit) {
  column_pass(m, out);
  const std::int64_t w = m.width;
  const auto n_w = static_cast<std::size_t>(w);
  std::vector<std::int64_t> v(n_w);      // the envelope's columns, left to right
  std::vector<std::int64_t> f(n_w);      // their F
  std::vector<std::int64_t> first(n_w);  // the first x where each is lowest
  std::vector<std::int64_t> sq(n_w);     // the row's squared distances
  for (std::int64_t y = 0; y < m.height; ++y) {
    float* o = out + y * w;
    std::int64_t n = 0;
    for (std::int64_t q = 0; q < w; ++q) {
      if (!(o[q] < kInf)) continue;
      const std::int64_t g = static_cast<std::int64_t>(o[q]);
      const std::int64_t fq = g * g + q * q;
      // Drop the last parabola b while q's meets it no further right than b
      // meets its predecessor a: b is then nowhere the lowest.
      while (n >= 2 && (fq - f[n - 1]) * (v[n - 1] - v[n - 2]) <= (f[n - 1] - f[n - 2]) * (q - v[n - 1])) --n;
      v[n] = q;
      f[n] = fq;
      ++n;
    }
    if (n == 0) {
      emit(o, nullptr, w);
      continue;
    }
    // Parabola k+1 is no higher than k from x = ceil((F_k+1 - F_k) / (2 (v_k+1 - v_k))) on.
    for (std::int64_t k = 1; k < n; ++k) {
      const std::int64_t num = f[k] - f[k - 1], den = 2 * (v[k] - v[k - 1]);
      first[k] = num / den + (num % den > 0 ? 1 : 0);
    }
    std::int64_t x = 0;
    for (std::int64_t k = 0; k < n && x < w; ++k) {
      const std::int64_t end = k + 1 < n ? std::min(first[k + 1], w) : w;
      const std::int64_t fk = f[k], vk2 = 2 * v[k];
      for (; x < end; ++x) sq[x] = fk - vk2 * x + x * x;
    }
    emit(o, sq.data(), w);
  }
}

inline double distance_of(std::int64_t sq, double resolution) {
  return std::sqrt(static_cast<double>(sq)) * resolution;
}

}  // namespace

void check_cost_travel_multiplier(double m) {
  if (!(std::isfinite(m) && m >= 0.0)) {
    throw InputError("cost_travel_multiplier must be a finite number >= 0, got " + number(m));
  }
  if (m > kMaxCostTravelMultiplier) {
    throw InputError("cost_travel_multiplier must be <= " + number(kMaxCostTravelMultiplier) + ", got " + number(m));
  }
}

void check_inflation_options(const InflationOptions& o) {
  const std::pair<const char*, double> values[] = {{"robot_radius", o.robot_radius},
                                                   {"inflation_radius", o.inflation_radius},
                                                   {"cost_scaling_factor", o.cost_scaling_factor},
                                                   {"cost_travel_multiplier", o.cost_travel_multiplier}};
  for (const auto& [name, v] : values) {
    if (!(std::isfinite(v) && v >= 0.0)) {
      throw InputError(std::string(name) + " must be a finite number >= 0, got " + number(v));
    }
  }
  check_cost_travel_multiplier(o.cost_travel_multiplier);
  if (o.inflation_radius < o.robot_radius) {
    throw InputError("inflation_radius (" + number(o.inflation_radius) + ") must be >= robot_radius (" +
                     number(o.robot_radius) + ")");
  }
  check_resolution(o.resolution);
}

MaskView mask_of(const Grid& grid) {
  // Inside the frame a Grid's cells are kFree (0) or kBlocked (1).
  const std::int64_t stride = grid.stride();
  return MaskView{grid.padded() + stride + 1, grid.width(), grid.height(), stride};
}

void distance_transform(const MaskView& mask, double resolution, float* out) {
  check_mask(mask);
  check_resolution(resolution);
  transform(mask, out, [resolution](float* o, const std::int64_t* sq, std::int64_t w) {
    if (sq == nullptr) {
      std::fill(o, o + w, kInf);
      return;
    }
    for (std::int64_t x = 0; x < w; ++x) o[x] = static_cast<float>(distance_of(sq[x], resolution));
  });
}

void inflate(const MaskView& mask, const InflationOptions& options, float* out) {
  check_mask(mask);
  check_inflation_options(options);
  const InflationOptions o = options;
  transform(mask, out, [&o](float* row, const std::int64_t* sq, std::int64_t w) {
    if (sq == nullptr) {
      std::fill(row, row + w, 1.0f);  // no obstacle anywhere: d = +inf
      return;
    }
    for (std::int64_t x = 0; x < w; ++x) row[x] = cost_at(distance_of(sq[x], o.resolution), o);
  });
}

std::vector<float> distance_transform(const Grid& grid, double resolution) {
  check_resolution(resolution);
  std::vector<float> out(static_cast<std::size_t>(grid.cell_count()));
  distance_transform(mask_of(grid), resolution, out.data());
  return out;
}

std::vector<float> inflate(const Grid& grid, const InflationOptions& options) {
  check_inflation_options(options);
  std::vector<float> out(static_cast<std::size_t>(grid.cell_count()));
  inflate(mask_of(grid), options, out.data());
  return out;
}

float inflation_cost(double distance, const InflationOptions& options) {
  check_inflation_options(options);
  return cost_at(distance, options);
}

}  // namespace mmp
