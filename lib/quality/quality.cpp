// Quality of a parameterization (see quality.hpp for the definitions).
//
// Three passes over fixed blocks of kBlock triangles, in parallel; each block writes its own
// partial result and the partials are combined serially in block order, so every sum (and
// so the report) is the same bit for bit for any number of threads:
//   pass 1: index and position checks (before anything else reads them);
//   pass 2: classification (degenerate, sign) and the angle and stretch statistics;
//   pass 3 (after the orientation and the totals S_uv, S_3d are known): flipped triangles
//     and the area distortion.
// The per-triangle geometry is one function, so the passes classify every triangle alike.
#include "isoparam/quality.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <string>

#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/detail/json_text.hpp"
#include "isoparam/detail/quality_json.hpp"

namespace isoparam {

void QualityOptions::validate() const {
  if (!(degenerate_relative_area >= 0.0 && degenerate_relative_area <= 0.1))
    throw InvalidInput("quality: degenerate_relative_area must be in [0, 0.1], got " +
                       format_double(degenerate_relative_area));
  if (histogram_bins < 1 || histogram_bins > 10000)
    throw InvalidInput("quality: histogram_bins must be in [1, 10000], got " +
                       std::to_string(histogram_bins));
  if (!(std::isfinite(angle_histogram_lo) && std::isfinite(angle_histogram_hi) &&
        angle_histogram_lo >= 1.0 && angle_histogram_lo < angle_histogram_hi))
    throw InvalidInput("quality: the angle histogram range needs 1 <= lo < hi (finite), got [" +
                       format_double(angle_histogram_lo) + ", " +
                       format_double(angle_histogram_hi) + ")");
  if (!(std::isfinite(area_histogram_lo) && std::isfinite(area_histogram_hi) &&
        area_histogram_lo < area_histogram_hi))
    throw InvalidInput("quality: the area histogram range needs lo < hi (finite), got [" +
                       format_double(area_histogram_lo) + ", " + format_double(area_histogram_hi) +
                       ")");
}

namespace {

constexpr std::size_t kBlock = 8192;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct TriGeometry {
  Vec3 e1{}, e2{};                    // p1 - p0, p2 - p0
  Vec2 d1{}, d2{};                    // q1 - q0, q2 - q0
  double a3 = 0.0;                    // 3-D area
  double auv = 0.0;                   // signed uv area
  double edge3 = 0.0, edge_uv = 0.0;  // longest edge, squared
  double mag3 = 0.0, mag_uv = 0.0;    // largest absolute coordinate of the three vertices
  bool finite = true;
};

using vec::dot;
using vec::cross;
using vec::sub;

inline TriGeometry geometry(const TriMesh& mesh, std::span<const Vec2> uv, std::size_t t) {
  const Triangle& tri = mesh.triangles[t];
  const Vec3& p0 = mesh.positions[tri[0]];
  const Vec3& p1 = mesh.positions[tri[1]];
  const Vec3& p2 = mesh.positions[tri[2]];
  const Vec2& q0 = uv[tri[0]];
  const Vec2& q1 = uv[tri[1]];
  const Vec2& q2 = uv[tri[2]];
  TriGeometry g;
  g.e1 = sub(p1, p0);
  g.e2 = sub(p2, p0);
  g.d1 = {q1[0] - q0[0], q1[1] - q0[1]};
  g.d2 = {q2[0] - q0[0], q2[1] - q0[1]};
  const Vec3 c = cross(g.e1, g.e2);
  g.a3 = 0.5 * std::sqrt(dot(c, c));
  g.auv = 0.5 * (g.d1[0] * g.d2[1] - g.d1[1] * g.d2[0]);
  g.finite = std::isfinite(g.auv) && std::isfinite(g.d1[0]) && std::isfinite(g.d1[1]) &&
             std::isfinite(g.d2[0]) && std::isfinite(g.d2[1]);
  const Vec3 e3 = sub(g.e2, g.e1);
  g.edge3 = std::max({dot(g.e1, g.e1), dot(g.e2, g.e2), dot(e3, e3)});
  const double u3x = g.d2[0] - g.d1[0], u3y = g.d2[1] - g.d1[1];
  g.edge_uv = std::max({g.d1[0] * g.d1[0] + g.d1[1] * g.d1[1],
                        g.d2[0] * g.d2[0] + g.d2[1] * g.d2[1], u3x * u3x + u3y * u3y});
  for (const Vec3* p : {&p0, &p1, &p2})
    g.mag3 = std::max({g.mag3, std::abs((*p)[0]), std::abs((*p)[1]), std::abs((*p)[2])});
  for (const Vec2* q : {&q0, &q1, &q2})
    g.mag_uv = std::max({g.mag_uv, std::abs((*q)[0]), std::abs((*q)[1])});
  return g;
}

struct Thresholds {
  double rel = 0.0;  // QualityOptions::degenerate_relative_area
};

enum class Kind : std::uint8_t { Valid, DegenerateUv, Degenerate3d, DegenerateBoth, NonFinite };

// Degenerate: area at most rel * (longest edge)^2 (a needle, a cap or a point: the shape,
// not the size, decides), or within the round-off of the area's own computation (the
// cross product of coordinate differences, each rounded relative to the largest
// coordinate, so its sign is not known).
inline bool degenerate_area(double twice_area, double edge2, double mag, double rel) {
  constexpr double eps = std::numeric_limits<double>::epsilon();
  const double edge = std::sqrt(edge2);
  return !(twice_area > 2.0 * rel * edge2 && twice_area > 16.0 * eps * mag * edge);
}

inline Kind classify(const TriGeometry& g, const Thresholds& th) {
  if (!g.finite) return Kind::NonFinite;
  const bool duv = degenerate_area(2.0 * std::abs(g.auv), g.edge_uv, g.mag_uv, th.rel);
  const bool d3 = degenerate_area(2.0 * g.a3, g.edge3, g.mag3, th.rel);
  if (duv && d3) return Kind::DegenerateBoth;
  if (duv) return Kind::DegenerateUv;
  if (d3) return Kind::Degenerate3d;
  return Kind::Valid;
}

// Angle and stretch measures of a valid triangle.
struct TriMeasures {
  double conformal;                     // sigma1 / sigma2 >= 1
  double stretch2;                      // (Gamma^2 + gamma^2) / 2
  double gamma_max;                     // Gamma = 1 / sigma2
  double angle_err_sum, angle_err_max;  // radians, over the three corners
};

inline TriMeasures measures(const TriGeometry& g) {
  // Frame of the 3-D triangle: x along e1; e1 -> (l1, 0), e2 -> (bx, by).
  const double l1 = std::sqrt(dot(g.e1, g.e1));
  const double dot0 = dot(g.e1, g.e2);
  const double bx = dot0 / l1;
  const double by = 2.0 * g.a3 / l1;
  // J = [d1 d2] * inverse([[l1, bx], [0, by]]).
  const double j00 = g.d1[0] / l1;
  const double j10 = g.d1[1] / l1;
  const double j01 = (g.d2[0] - g.d1[0] * bx / l1) / by;
  const double j11 = (g.d2[1] - g.d1[1] * bx / l1) / by;
  // Singular values of a 2x2 matrix, stable: sigma1 = |(E, H)| + |(F, G)|.
  const double e = 0.5 * (j00 + j11), f = 0.5 * (j00 - j11);
  const double gg = 0.5 * (j10 + j01), h = 0.5 * (j10 - j01);
  const double sigma1 = std::sqrt(e * e + h * h) + std::sqrt(f * f + gg * gg);
  const double det = std::abs(g.auv) / g.a3;  // sigma1 * sigma2
  const double sigma2 = det / sigma1;
  TriMeasures m;
  m.conformal = std::max(1.0, sigma1 / sigma2);
  const double big = 1.0 / sigma2, small = 1.0 / sigma1;
  m.stretch2 = 0.5 * (big * big + small * small);
  m.gamma_max = big;
  // Corner angle differences: with (c, s) = (dot, |cross|) at a corner in 3-D and (c', s')
  // in uv, the angles are atan2(s, c) and atan2(s', c'), and their difference is
  // atan2(s c' - c s', c c' + s s') (one atan2 per corner; the lengths cancel). |cross| is
  // twice the area at every corner.
  const double s3 = 2.0 * g.a3, su = 2.0 * std::abs(g.auv);
  const double c30 = dot0, c31 = dot(g.e1, g.e1) - dot0, c32 = dot(g.e2, g.e2) - dot0;
  const double du = g.d1[0] * g.d2[0] + g.d1[1] * g.d2[1];
  const double cu0 = du, cu1 = g.d1[0] * g.d1[0] + g.d1[1] * g.d1[1] - du;
  const double cu2 = g.d2[0] * g.d2[0] + g.d2[1] * g.d2[1] - du;
  auto diff = [&](double c3, double cu) {
    return std::abs(std::atan2(s3 * cu - c3 * su, c3 * cu + s3 * su));
  };
  const double x0 = diff(c30, cu0), x1 = diff(c31, cu1), x2 = diff(c32, cu2);
  m.angle_err_sum = x0 + x1 + x2;
  m.angle_err_max = std::max({x0, x1, x2});
  return m;
}

struct Histogrammer {
  double lo, hi, scale;
  std::uint32_t bins;
  Histogrammer(double lo_, double hi_, std::uint32_t bins_)
      : lo(lo_), hi(hi_), scale(static_cast<double>(bins_) / (hi_ - lo_)), bins(bins_) {}
  // Bin index, or bins for "below", bins + 1 for "above".
  std::uint32_t index(double x) const {
    if (x < lo) return bins;
    if (!(x < hi)) return bins + 1;
    const auto b = static_cast<std::uint32_t>((x - lo) * scale);
    return std::min(b, bins - 1);
  }
};

// Reports stage "quality" to `mon` before each block: pass `pass` of 3 (fractions).
template <class Partial, class Kernel>
std::vector<Partial> run_blocks(std::size_t n, const Partial& init, const Kernel& kernel,
                                Progress* mon = nullptr, int pass = 0) {
  const std::size_t nblocks = (n + kBlock - 1) / kBlock;
  std::vector<Partial> parts(nblocks, init);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nblocks, 1),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t b = r.begin(); b != r.end(); ++b) {
                        if (mon)
                          mon->report("quality", (pass + static_cast<double>(b) /
                                                             static_cast<double>(nblocks)) /
                                                     3.0);
                        kernel(b * kBlock, std::min(n, (b + 1) * kBlock), parts[b]);
                      }
                    });
  return parts;
}

struct Pass1 {
  std::uint64_t bad_triangle = std::numeric_limits<std::uint64_t>::max();
};

struct Pass2 {
  std::uint64_t valid = 0, pos = 0, neg = 0, deg_uv = 0, deg_3d = 0, nonfinite = 0;
  double signed_uv = 0.0, s_uv = 0.0, s_a3 = 0.0;
  double conformal_sum = 0.0, conformal_max = 0.0, conformal_area = 0.0;
  double angle_err_sum = 0.0, angle_err_max = 0.0;
  double stretch_area = 0.0, gamma_max = 0.0;
  std::vector<std::uint64_t> hist;  // bins + 2 (below, above)
  std::vector<std::uint32_t> degenerate;
};

struct Pass3 {
  double abs_sum = 0.0, abs_max = 0.0, sq_area = 0.0;
  std::vector<std::uint64_t> hist;
  std::vector<std::uint32_t> flipped;
};

struct Common {
  Thresholds th;
  std::uint64_t valid = 0, pos = 0, neg = 0;
  double signed_uv = 0.0;
  int orientation = 1;
};

void check_sizes(const TriMesh& mesh, std::span<const Vec2> uv) {
  if (uv.size() != mesh.positions.size())
    throw InvalidInput("quality: " + std::to_string(uv.size()) + " uv points for " +
                       std::to_string(mesh.positions.size()) +
                       " mesh vertices; pass one uv point per vertex");
  if (mesh.triangles.size() > std::numeric_limits<std::uint32_t>::max())
    throw InvalidInput("quality: more than 2^32 - 1 triangles");
}

// Checks the indices and positions before any pass reads them.
void pass1(const TriMesh& mesh) {
  const std::size_t n = mesh.triangles.size();
  const std::size_t nv = mesh.positions.size();
  const auto parts = run_blocks(n, Pass1{}, [&](std::size_t lo, std::size_t hi, Pass1& p) {
    for (std::size_t t = lo; t < hi && p.bad_triangle == std::numeric_limits<std::uint64_t>::max();
         ++t) {
      const Triangle& tri = mesh.triangles[t];
      bool bad = tri[0] >= nv || tri[1] >= nv || tri[2] >= nv;
      for (int c = 0; c < 3 && !bad; ++c)
        for (int a = 0; a < 3; ++a) bad = bad || !std::isfinite(mesh.positions[tri[c]][a]);
      if (bad) p.bad_triangle = t;
    }
  });
  std::uint64_t bad = std::numeric_limits<std::uint64_t>::max();
  for (const Pass1& p : parts) bad = std::min(bad, p.bad_triangle);
  if (bad != std::numeric_limits<std::uint64_t>::max()) {
    const Triangle& tri = mesh.triangles[bad];
    throw InvalidInput("quality: triangle " + std::to_string(bad) + " (" + std::to_string(tri[0]) +
                       ", " + std::to_string(tri[1]) + ", " + std::to_string(tri[2]) +
                       ") has a vertex index out of range [0, " + std::to_string(nv) +
                       ") or a non-finite vertex position");
  }
}

int majority(std::uint64_t pos, std::uint64_t neg, double signed_uv) {
  if (pos != neg) return pos > neg ? 1 : -1;
  return signed_uv < 0.0 ? -1 : 1;
}

void fill_histogram(Histogram& h, double lo, double hi, std::span<const std::uint64_t> counts) {
  h.lo = lo;
  h.hi = hi;
  const std::size_t bins = counts.size() - 2;
  h.counts.assign(counts.begin(), counts.begin() + static_cast<std::ptrdiff_t>(bins));
  h.below = counts[bins];
  h.above = counts[bins + 1];
}

// reduce: null for a whole mesh; else the sums over the parts (quality.hpp).
template <bool Full>
QualityReport evaluate(const TriMesh& mesh, std::span<const Vec2> uv, const QualityOptions& opt,
                       const QualityReduce* reduce = nullptr) {
  opt.validate();
  Progress mon(opt.progress_hook);
  mon.report("quality", 0.0);
  check_sizes(mesh, uv);
  const std::size_t n = mesh.triangles.size();
  QualityReport rep;
  rep.triangles = n;
  if (!reduce) {
    pass1(mesh);
  } else {  // every part learns whether any part's triangles are invalid, before the sums
    std::optional<InvalidInput> mine;
    try {
      pass1(mesh);
    } catch (const InvalidInput& e) {
      mine = e;
    }
    std::uint64_t c[2] = {mine ? 1u : 0u, n};
    (*reduce)(c, {}, {});
    if (mine) throw *mine;
    if (c[0])
      throw InvalidInput("quality: a triangle of another part of the mesh has a vertex index "
                         "out of range or a non-finite vertex position");
    rep.triangles = c[1];
  }
  const Thresholds th{opt.degenerate_relative_area};

  // Pass 2.
  const Histogrammer ah(opt.angle_histogram_lo, opt.angle_histogram_hi, opt.histogram_bins);
  Pass2 init2;
  if constexpr (Full) init2.hist.assign(opt.histogram_bins + 2, 0);
  const auto parts2 = run_blocks(n, init2, [&](std::size_t lo, std::size_t hi, Pass2& p) {
    for (std::size_t t = lo; t < hi; ++t) {
      const TriGeometry g = geometry(mesh, uv, t);
      const Kind kind = classify(g, th);
      if (kind != Kind::Valid) {
        p.degenerate.push_back(static_cast<std::uint32_t>(t));
        if (kind == Kind::NonFinite) ++p.nonfinite;
        if (kind == Kind::DegenerateUv || kind == Kind::DegenerateBoth) ++p.deg_uv;
        if (kind == Kind::Degenerate3d || kind == Kind::DegenerateBoth) ++p.deg_3d;
        continue;
      }
      ++p.valid;
      (g.auv > 0.0 ? p.pos : p.neg) += 1;
      p.signed_uv += g.auv;
      if constexpr (Full) {
        p.s_uv += std::abs(g.auv);
        p.s_a3 += g.a3;
        const TriMeasures m = measures(g);
        p.conformal_sum += m.conformal;
        p.conformal_max = std::max(p.conformal_max, m.conformal);
        p.conformal_area += g.a3 * m.conformal;
        p.angle_err_sum += m.angle_err_sum;
        p.angle_err_max = std::max(p.angle_err_max, m.angle_err_max);
        p.stretch_area += g.a3 * m.stretch2;
        p.gamma_max = std::max(p.gamma_max, m.gamma_max);
        ++p.hist[ah.index(m.conformal)];
      }
    }
  }, &mon, 1);
  Pass2 t2;
  if constexpr (Full) t2.hist.assign(opt.histogram_bins + 2, 0);
  for (const Pass2& p : parts2) {
    t2.valid += p.valid;
    t2.pos += p.pos;
    t2.neg += p.neg;
    t2.deg_uv += p.deg_uv;
    t2.deg_3d += p.deg_3d;
    t2.nonfinite += p.nonfinite;
    t2.signed_uv += p.signed_uv;
    t2.s_uv += p.s_uv;
    t2.s_a3 += p.s_a3;
    t2.conformal_sum += p.conformal_sum;
    t2.conformal_max = std::max(t2.conformal_max, p.conformal_max);
    t2.conformal_area += p.conformal_area;
    t2.angle_err_sum += p.angle_err_sum;
    t2.angle_err_max = std::max(t2.angle_err_max, p.angle_err_max);
    t2.stretch_area += p.stretch_area;
    t2.gamma_max = std::max(t2.gamma_max, p.gamma_max);
    for (std::size_t b = 0; b < p.hist.size(); ++b) t2.hist[b] += p.hist[b];
    rep.degenerate_triangles.insert(rep.degenerate_triangles.end(), p.degenerate.begin(),
                                    p.degenerate.end());
  }
  std::uint64_t degenerate = rep.degenerate_triangles.size();
  if (reduce) {
    std::vector<std::uint64_t> c = {t2.valid, t2.pos,       t2.neg,    t2.deg_uv,
                                    t2.deg_3d, t2.nonfinite, degenerate};
    c.insert(c.end(), t2.hist.begin(), t2.hist.end());
    double sums[7] = {t2.signed_uv,    t2.s_uv,        t2.s_a3,        t2.conformal_sum,
                      t2.conformal_area, t2.angle_err_sum, t2.stretch_area};
    double maxima[3] = {t2.conformal_max, t2.angle_err_max, t2.gamma_max};
    (*reduce)(c, sums, maxima);
    t2.valid = c[0], t2.pos = c[1], t2.neg = c[2], t2.deg_uv = c[3], t2.deg_3d = c[4];
    t2.nonfinite = c[5], degenerate = c[6];
    std::copy(c.begin() + 7, c.end(), t2.hist.begin());
    t2.signed_uv = sums[0], t2.s_uv = sums[1], t2.s_a3 = sums[2], t2.conformal_sum = sums[3];
    t2.conformal_area = sums[4], t2.angle_err_sum = sums[5], t2.stretch_area = sums[6];
    t2.conformal_max = maxima[0], t2.angle_err_max = maxima[1], t2.gamma_max = maxima[2];
  }
  rep.valid = t2.valid;
  rep.orientation = majority(t2.pos, t2.neg, t2.signed_uv);
  rep.flipped = rep.orientation > 0 ? t2.neg : t2.pos;
  rep.degenerate = degenerate;
  rep.degenerate_uv = t2.deg_uv;
  rep.degenerate_3d = t2.deg_3d;
  rep.nonfinite = t2.nonfinite;

  // Pass 3: flipped triangles (and, for the full report, the area distortion).
  const double log_scale = (t2.s_uv > 0.0 && t2.s_a3 > 0.0) ? std::log(t2.s_uv / t2.s_a3) : 0.0;
  const Histogrammer rh(opt.area_histogram_lo, opt.area_histogram_hi, opt.histogram_bins);
  const int orient = rep.orientation;
  const bool need3 = Full ? t2.valid > 0 : rep.flipped > 0;
  Pass3 t3;
  if constexpr (Full) t3.hist.assign(opt.histogram_bins + 2, 0);
  if (need3) {
    const auto parts3 = run_blocks(n, t3, [&](std::size_t lo, std::size_t hi, Pass3& p) {
      for (std::size_t t = lo; t < hi; ++t) {
        const TriGeometry g = geometry(mesh, uv, t);
        if (classify(g, th) != Kind::Valid) continue;
        if ((g.auv > 0.0 ? 1 : -1) != orient) p.flipped.push_back(static_cast<std::uint32_t>(t));
        if constexpr (Full) {
          const double r = std::log(std::abs(g.auv) / g.a3) - log_scale;
          p.abs_sum += std::abs(r);
          p.abs_max = std::max(p.abs_max, std::abs(r));
          p.sq_area += g.a3 * r * r;
          ++p.hist[rh.index(r)];
        }
      }
    }, &mon, 2);
    for (const Pass3& p : parts3) {
      t3.abs_sum += p.abs_sum;
      t3.abs_max = std::max(t3.abs_max, p.abs_max);
      t3.sq_area += p.sq_area;
      for (std::size_t b = 0; b < p.hist.size(); ++b) t3.hist[b] += p.hist[b];
      rep.flipped_triangles.insert(rep.flipped_triangles.end(), p.flipped.begin(), p.flipped.end());
    }
    if (reduce) {  // need3 is the same on every part (whole counts)
      double sums[2] = {t3.abs_sum, t3.sq_area}, maxima[1] = {t3.abs_max};
      (*reduce)(t3.hist, sums, maxima);
      t3.abs_sum = sums[0], t3.sq_area = sums[1], t3.abs_max = maxima[0];
    }
  }

  if constexpr (Full) {
    rep.area_3d = t2.s_a3;
    rep.area_uv = t2.s_uv;
    fill_histogram(rep.angle_histogram, opt.angle_histogram_lo, opt.angle_histogram_hi, t2.hist);
    fill_histogram(rep.area_histogram, opt.area_histogram_lo, opt.area_histogram_hi, t3.hist);
    if (t2.valid == 0) {
      for (double* x : {&rep.conformal_mean, &rep.conformal_max, &rep.conformal_area_mean,
                        &rep.angle_error_mean_deg, &rep.angle_error_max_deg, &rep.area_log_mean,
                        &rep.area_log_max, &rep.area_log_rms, &rep.stretch_l2, &rep.stretch_linf})
        *x = kNaN;
    } else {
      const double count = static_cast<double>(t2.valid);
      constexpr double deg = 180.0 / std::numbers::pi;
      const double norm = std::sqrt(t2.s_uv / t2.s_a3);
      rep.conformal_mean = t2.conformal_sum / count;
      rep.conformal_max = t2.conformal_max;
      rep.conformal_area_mean = t2.conformal_area / t2.s_a3;
      rep.angle_error_mean_deg = t2.angle_err_sum / (3.0 * count) * deg;
      rep.angle_error_max_deg = t2.angle_err_max * deg;
      rep.area_log_mean = t3.abs_sum / count;
      rep.area_log_max = t3.abs_max;
      rep.area_log_rms = std::sqrt(t3.sq_area / t2.s_a3);
      rep.stretch_l2 = std::sqrt(t2.stretch_area / t2.s_a3) * norm;
      rep.stretch_linf = t2.gamma_max * norm;
    }
  }
  mon.done("quality");
  return rep;
}

nlohmann::ordered_json number(double x) {
  return std::isfinite(x) ? nlohmann::ordered_json(x) : nlohmann::ordered_json();
}

nlohmann::ordered_json histogram_json(const Histogram& h) {
  return {{"lo", number(h.lo)},
          {"hi", number(h.hi)},
          {"counts", h.counts},
          {"below", h.below},
          {"above", h.above}};
}

}  // namespace

QualityReport quality(const TriMesh& mesh, std::span<const Vec2> uv,
                      const QualityOptions& options) {
  return evaluate<true>(mesh, uv, options);
}

QualityReport quality(const TriMesh& mesh, std::span<const Vec2> uv,
                      const QualityOptions& options, const QualityReduce& reduce) {
  if (!reduce) throw InvalidInput("quality: the reduction over the mesh's parts is empty");
  return evaluate<true>(mesh, uv, options, &reduce);
}

OrientationReport classify_orientation(const TriMesh& mesh, std::span<const Vec2> uv,
                                       const QualityOptions& options) {
  QualityReport rep = evaluate<false>(mesh, uv, options);
  OrientationReport out;
  out.orientation = rep.orientation;
  out.flipped = std::move(rep.flipped_triangles);
  out.degenerate = std::move(rep.degenerate_triangles);
  return out;
}

namespace detail {

nlohmann::ordered_json quality_json(const QualityReport& r) {
  nlohmann::ordered_json j;
  j["triangles"] = r.triangles;
  j["valid"] = r.valid;
  j["orientation"] = r.orientation;
  j["flipped"] = r.flipped;
  j["degenerate"] = r.degenerate;
  j["degenerate_uv"] = r.degenerate_uv;
  j["degenerate_3d"] = r.degenerate_3d;
  j["nonfinite"] = r.nonfinite;
  j["area_3d"] = number(r.area_3d);
  j["area_uv"] = number(r.area_uv);
  j["angle"] = {{"conformal_mean", number(r.conformal_mean)},
                {"conformal_max", number(r.conformal_max)},
                {"conformal_area_mean", number(r.conformal_area_mean)},
                {"error_mean_deg", number(r.angle_error_mean_deg)},
                {"error_max_deg", number(r.angle_error_max_deg)},
                {"histogram", histogram_json(r.angle_histogram)}};
  j["area"] = {{"log_mean", number(r.area_log_mean)},
               {"log_max", number(r.area_log_max)},
               {"log_rms", number(r.area_log_rms)},
               {"histogram", histogram_json(r.area_histogram)}};
  j["stretch"] = {{"l2", number(r.stretch_l2)}, {"linf", number(r.stretch_linf)}};
  return j;
}

}  // namespace detail

std::string to_json(const QualityReport& report) {
  return detail::dump_json(detail::quality_json(report));
}

}  // namespace isoparam
