#include "mmp/obstacles.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "mmp/errors.hpp"
#include "mmp/limits.hpp"

namespace mmp {

void block_horizontal(Grid& grid, const Barrier& b) {
  if (b.line < 0 || b.line >= grid.height()) return;
  const std::int32_t from = std::max(std::min(b.from, b.to), 0);
  const std::int32_t to = std::min(std::max(b.from, b.to), grid.width() - 1);
  for (std::int32_t x = from; x <= to; ++x) grid.set_blocked(x, b.line);
}

void block_vertical(Grid& grid, const Barrier& b) {
  if (b.line < 0 || b.line >= grid.width()) return;
  const std::int32_t from = std::max(std::min(b.from, b.to), 0);
  const std::int32_t to = std::min(std::max(b.from, b.to), grid.height() - 1);
  for (std::int32_t y = from; y <= to; ++y) grid.set_blocked(b.line, y);
}

const char* kind_name(IrregularObstacle::Kind kind) {
  switch (kind) {
    case IrregularObstacle::Kind::Polygon: return "polygon";
    case IrregularObstacle::Kind::Circle: return "circle";
    case IrregularObstacle::Kind::Mask: return "mask";
  }
  return "?";
}

namespace {

bool finite(const Eigen::Vector2d& p) { return std::isfinite(p.x()) && std::isfinite(p.y()); }

// Does segment p0 -> p1 meet the open square of cell (cx, cy)? Clipping with
// strict inequalities, so a segment that only runs along the square's edge or
// touches its corner does not count.
bool segment_meets_open_cell(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, double cx, double cy) {
  double lo = -INFINITY, hi = INFINITY;  // open interval of t inside the open square
  const double mins[2] = {cx - 0.5, cy - 0.5};
  const double maxs[2] = {cx + 0.5, cy + 0.5};
  for (int axis = 0; axis < 2; ++axis) {
    const double p = p0[axis];
    const double d = p1[axis] - p0[axis];
    if (d == 0.0) {
      if (!(mins[axis] < p && p < maxs[axis])) return false;
      continue;
    }
    double a = (mins[axis] - p) / d, b = (maxs[axis] - p) / d;
    if (a > b) std::swap(a, b);
    lo = std::max(lo, a);
    hi = std::min(hi, b);
  }
  // {t in [0, 1]} intersected with the open interval (lo, hi).
  return lo < hi && lo < 1.0 && hi > 0.0;
}

// Sorted cells, centroid given: fills the skeleton (two unit-width segments
// crossing at the centroid, spanning the blocked cells' extent).
void finish(IrregularObstacle& ob, std::vector<std::uint8_t>& mark, std::int32_t x0, std::int32_t y0, std::int32_t w,
            std::int32_t h, const char* what) {
  ob.cells.clear();
  for (std::int32_t y = 0; y < h; ++y)
    for (std::int32_t x = 0; x < w; ++x)
      if (mark[static_cast<std::size_t>(y) * w + x]) ob.cells.push_back(Cell(x0 + x, y0 + y));
  if (ob.cells.empty()) throw InputError(std::string(what) + " covers no cell of the map");
  std::int32_t xmin = ob.cells.front().x(), xmax = xmin, ymin = ob.cells.front().y(), ymax = ob.cells.back().y();
  for (const Cell& c : ob.cells) {
    xmin = std::min(xmin, c.x());
    xmax = std::max(xmax, c.x());
  }
  const auto clampi = [](double v, std::int32_t lo, std::int32_t hi) {
    const double r = std::round(v);
    if (r < lo) return lo;
    if (r > hi) return hi;
    return static_cast<std::int32_t>(r);
  };
  const std::int32_t cx = clampi(ob.center.x(), xmin, xmax);
  const std::int32_t cy = clampi(ob.center.y(), ymin, ymax);
  ob.skeleton_horizontal = Barrier{cy, xmin, xmax};
  ob.skeleton_vertical = Barrier{cx, ymin, ymax};
}

struct Window {
  std::int32_t x0, y0, w, h;
};

// Candidate cells for a shape with bounding box [minx, maxx] x [miny, maxy],
// clipped to the map; w = 0 when none is inside.
Window clip_window(double minx, double miny, double maxx, double maxy, std::int32_t width, std::int32_t height) {
  const double x0 = std::floor(minx + 0.5) - 1, x1 = std::ceil(maxx - 0.5) + 1;
  const double y0 = std::floor(miny + 0.5) - 1, y1 = std::ceil(maxy - 0.5) + 1;
  const double cx0 = std::max(x0, 0.0), cx1 = std::min(x1, width - 1.0);
  const double cy0 = std::max(y0, 0.0), cy1 = std::min(y1, height - 1.0);
  if (cx0 > cx1 || cy0 > cy1) return Window{0, 0, 0, 0};
  return Window{static_cast<std::int32_t>(cx0), static_cast<std::int32_t>(cy0),
                static_cast<std::int32_t>(cx1 - cx0 + 1), static_cast<std::int32_t>(cy1 - cy0 + 1)};
}

Window window_for(double minx, double miny, double maxx, double maxy, std::int32_t width, std::int32_t height,
                  const char* what) {
  const Window win = clip_window(minx, miny, maxx, maxy, width, height);
  if (win.w == 0) throw InputError(std::string(what) + " lies entirely outside the map");
  return win;
}

}  // namespace

IrregularObstacle make_polygon(std::vector<Eigen::Vector2d> vertices, std::int32_t width, std::int32_t height) {
  if (vertices.size() < 3) throw InputError("polygon needs at least 3 vertices");
  if (static_cast<std::int64_t>(vertices.size()) > limits::kMaxPolygonVertices) {
    throw InputError("polygon has more than " + std::to_string(limits::kMaxPolygonVertices) + " vertices");
  }
  double minx = INFINITY, miny = INFINITY, maxx = -INFINITY, maxy = -INFINITY;
  for (const auto& v : vertices) {
    if (!finite(v) || std::abs(v.x()) > 1e9 || std::abs(v.y()) > 1e9) {
      throw InputError("polygon vertex coordinates must be finite numbers within +-1e9");
    }
    minx = std::min(minx, v.x());
    maxx = std::max(maxx, v.x());
    miny = std::min(miny, v.y());
    maxy = std::max(maxy, v.y());
  }
  IrregularObstacle ob;
  ob.kind = IrregularObstacle::Kind::Polygon;
  ob.vertices = std::move(vertices);

  // Area centroid (shoelace); a degenerate polygon falls back to the vertex mean.
  double area2 = 0, cx = 0, cy = 0;
  const std::size_t n = ob.vertices.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& a = ob.vertices[i];
    const auto& b = ob.vertices[(i + 1) % n];
    const double cross = a.x() * b.y() - b.x() * a.y();
    area2 += cross;
    cx += (a.x() + b.x()) * cross;
    cy += (a.y() + b.y()) * cross;
  }
  if (std::abs(area2) > 1e-12) {
    ob.center = Eigen::Vector2d(cx / (3 * area2), cy / (3 * area2));
  } else {
    Eigen::Vector2d sum(0, 0);
    for (const auto& v : ob.vertices) sum += v;
    ob.center = sum / static_cast<double>(n);
  }

  const Window win = window_for(minx, miny, maxx, maxy, width, height, "polygon");
  std::vector<std::uint8_t> mark(static_cast<std::size_t>(win.w) * win.h, 0);
  // A cell's open square meets the polygon iff its centre is inside or an
  // edge passes through it (otherwise the square is wholly in or out).
  // Centres: one scanline per row, crossings by the even-odd rule (an edge
  // counts when exactly one end is above the row). Cost
  // O(rows x vertices + area), not O(cells x vertices).
  std::vector<double> xs;
  for (std::int32_t y = 0; y < win.h; ++y) {
    const double py = win.y0 + y;
    xs.clear();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
      const auto& a = ob.vertices[i];
      const auto& b = ob.vertices[j];
      if ((a.y() > py) != (b.y() > py)) xs.push_back(a.x() + (py - a.y()) * (b.x() - a.x()) / (b.y() - a.y()));
    }
    std::sort(xs.begin(), xs.end());
    // Inside iff an odd number of crossings lie at or left of the centre:
    // centres px with xs[k] <= px < xs[k + 1] for even k.
    for (std::size_t k = 0; k + 1 < xs.size(); k += 2) {
      const double lo = std::max(std::ceil(xs[k]), static_cast<double>(win.x0));
      const double hi = std::min(std::ceil(xs[k + 1]) - 1, static_cast<double>(win.x0 + win.w - 1));
      for (double x = lo; x <= hi; ++x) {
        mark[static_cast<std::size_t>(y) * win.w + static_cast<std::size_t>(x - win.x0)] = 1;
      }
    }
  }
  // Edges: per row band the edge crosses, only the cells around its x-span
  // there are tested, so a long edge costs its length, not its bounding box.
  for (std::size_t i = 0; i < n; ++i) {
    const auto& a = ob.vertices[i];
    const auto& b = ob.vertices[(i + 1) % n];
    const double dy = b.y() - a.y(), dx = b.x() - a.x();
    const double rlo = std::max(std::floor(std::min(a.y(), b.y()) + 0.5) - 1, static_cast<double>(win.y0));
    const double rhi = std::min(std::ceil(std::max(a.y(), b.y()) - 0.5) + 1, static_cast<double>(win.y0 + win.h - 1));
    for (double r = rlo; r <= rhi; ++r) {
      double t0 = 0.0, t1 = 1.0;
      if (dy != 0.0) {
        double u0 = (r - 0.5 - a.y()) / dy, u1 = (r + 0.5 - a.y()) / dy;
        if (u0 > u1) std::swap(u0, u1);
        t0 = std::max(t0, u0);
        t1 = std::min(t1, u1);
        if (t0 > t1) continue;
      } else if (std::abs(a.y() - r) > 0.5) {
        continue;
      }
      const double xa = a.x() + t0 * dx, xb = a.x() + t1 * dx;
      const double clo = std::max(std::floor(std::min(xa, xb) + 0.5) - 1, static_cast<double>(win.x0));
      const double chi = std::min(std::ceil(std::max(xa, xb) - 0.5) + 1, static_cast<double>(win.x0 + win.w - 1));
      const auto row = static_cast<std::size_t>(r - win.y0) * win.w;
      for (double x = clo; x <= chi; ++x) {
        auto& m = mark[row + static_cast<std::size_t>(x - win.x0)];
        if (!m && segment_meets_open_cell(a, b, x, r)) m = 1;
      }
    }
  }
  finish(ob, mark, win.x0, win.y0, win.w, win.h, "polygon");
  return ob;
}

IrregularObstacle make_circle(const Eigen::Vector2d& center, double radius, std::int32_t width, std::int32_t height) {
  if (!finite(center) || std::abs(center.x()) > 1e9 || std::abs(center.y()) > 1e9) {
    throw InputError("circle centre must be finite numbers within +-1e9");
  }
  if (!std::isfinite(radius) || radius <= 0 || radius > 1e6) {
    throw InputError("circle radius must be a number in (0, 1e6]");
  }
  IrregularObstacle ob;
  ob.kind = IrregularObstacle::Kind::Circle;
  ob.center = center;
  ob.radius = radius;
  const Window win = window_for(center.x() - radius, center.y() - radius, center.x() + radius, center.y() + radius,
                                width, height, "circle");
  std::vector<std::uint8_t> mark(static_cast<std::size_t>(win.w) * win.h, 0);
  for (std::int32_t y = 0; y < win.h; ++y) {
    for (std::int32_t x = 0; x < win.w; ++x) {
      // Distance from the centre to the closed cell square; the closed disk
      // meets the open square iff that distance is below the radius.
      const double px = win.x0 + x, py = win.y0 + y;
      const double dx = std::max(std::abs(center.x() - px) - 0.5, 0.0);
      const double dy = std::max(std::abs(center.y() - py) - 0.5, 0.0);
      if (dx * dx + dy * dy < radius * radius) mark[static_cast<std::size_t>(y) * win.w + x] = 1;
    }
  }
  finish(ob, mark, win.x0, win.y0, win.w, win.h, "circle");
  return ob;
}

IrregularObstacle make_mask(const std::vector<Cell>& cells, std::int32_t width, std::int32_t height) {
  if (cells.empty()) throw InputError("mask obstacle needs at least one cell");
  if (static_cast<std::int64_t>(cells.size()) > limits::kMaxMaskCells) {
    throw InputError("mask obstacle has too many cells");
  }
  IrregularObstacle ob;
  ob.kind = IrregularObstacle::Kind::Mask;
  std::int32_t xmin = width, ymin = height, xmax = -1, ymax = -1;
  Eigen::Vector2d sum(0, 0);
  std::size_t inside = 0;
  for (const Cell& c : cells) {
    if (c.x() < 0 || c.y() < 0 || c.x() >= width || c.y() >= height) continue;
    xmin = std::min(xmin, c.x());
    xmax = std::max(xmax, c.x());
    ymin = std::min(ymin, c.y());
    ymax = std::max(ymax, c.y());
    sum += c.cast<double>();
    ++inside;
  }
  if (inside == 0) throw InputError("mask obstacle lies entirely outside the map");
  ob.center = sum / static_cast<double>(inside);
  const std::int32_t w = xmax - xmin + 1, h = ymax - ymin + 1;
  std::vector<std::uint8_t> mark(static_cast<std::size_t>(w) * h, 0);
  for (const Cell& c : cells) {
    if (c.x() < 0 || c.y() < 0 || c.x() >= width || c.y() >= height) continue;
    mark[static_cast<std::size_t>(c.y() - ymin) * w + (c.x() - xmin)] = 1;
  }
  finish(ob, mark, xmin, ymin, w, h, "mask obstacle");
  return ob;
}

void block_obstacle(Grid& grid, const IrregularObstacle& obstacle) {
  for (const Cell& c : obstacle.cells) grid.set_blocked(c.x(), c.y());
}

}  // namespace mmp
