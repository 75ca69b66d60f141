// The alpha search (scan, then golden section), its JSON and its plot.
#include "isoparam/alpha_search.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>

#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/detail/timing.hpp"

namespace isoparam {

void AlphaSearchOptions::validate() const {
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi))
    throw InvalidInput("alpha search: interval [" + format_double(lo) + ", " + format_double(hi) +
                       "] must be finite with lo < hi");
  if (!(std::isfinite(tolerance) && tolerance > 0.0))
    throw InvalidInput("alpha search: tolerance " + format_double(tolerance) +
                       " must be finite and > 0");
  if (scan_points < 3 || scan_points > 1000)
    throw InvalidInput("alpha search: scan_points " + std::to_string(scan_points) +
                       " must be in [3, 1000]");
  if (max_evaluations < scan_points + 2)
    throw InvalidInput("alpha search: max_evaluations " + std::to_string(max_evaluations) +
                       " must be at least scan_points + 2 = " + std::to_string(scan_points + 2));
}

namespace {

/// NaN (a failed evaluation) compares as +infinity.
double score(double v) { return std::isnan(v) ? std::numeric_limits<double>::infinity() : v; }

}  // namespace

AlphaSearchResult search_alpha(const AlphaObjective& objective, const AlphaSearchOptions& o,
                               const std::string& name) {
  o.validate();
  if (!objective) throw InvalidInput("alpha search: no objective given");
  const auto t0 = std::chrono::steady_clock::now();
  AlphaSearchResult res;
  res.objective = name;
  res.lo = o.lo;
  res.hi = o.hi;
  std::vector<AlphaSample> samples;
  const auto eval = [&](double alpha) {
    AlphaSample s;
    s.alpha = alpha;
    try {
      s.objective = objective(alpha);
      if (std::isnan(s.objective)) s.error = "the objective is NaN";
    } catch (const AlphaEvaluationFailed& e) {
      s.objective = std::numeric_limits<double>::quiet_NaN();
      s.error = e.what();
    } catch (const InvalidInput& e) {
      s.objective = std::numeric_limits<double>::quiet_NaN();
      s.error = e.what();
    } catch (const TopologyError& e) {
      s.objective = std::numeric_limits<double>::quiet_NaN();
      s.error = e.what();
    }
    samples.push_back(s);
    return score(s.objective);
  };

  // Scan.
  const std::uint32_t n = o.scan_points;
  std::vector<double> xs(n), fs(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    // (hi - lo) i / (n - 1) rounds once for the usual round intervals: -0.5 + 0.5 is 0.
    xs[i] = i + 1 == n ? o.hi
                       : o.lo + (o.hi - o.lo) * static_cast<double>(i) / static_cast<double>(n - 1);
    fs[i] = eval(xs[i]);
  }
  std::uint32_t bi = 0;
  for (std::uint32_t i = 1; i < n; ++i)
    if (fs[i] < fs[bi]) bi = i;
  double a = xs[bi == 0 ? 0 : bi - 1], b = xs[bi + 1 == n ? n - 1 : bi + 1];

  // Golden section on [a, b].
  const double inv_phi = (std::sqrt(5.0) - 1.0) / 2.0;  // 0.618...
  bool any_finite = false;
  for (double v : fs) any_finite = any_finite || std::isfinite(v);
  if (any_finite) {
    double c = b - inv_phi * (b - a), d = a + inv_phi * (b - a);
    double fc = eval(c), fd = eval(d);
    while (b - a > o.tolerance && samples.size() < o.max_evaluations) {
      if (fc <= fd) {  // ties: keep the lower part (smaller alpha)
        b = d;
        d = c;
        fd = fc;
        c = b - inv_phi * (b - a);
        fc = eval(c);
      } else {
        a = c;
        c = d;
        fc = fd;
        d = a + inv_phi * (b - a);
        fd = eval(d);
      }
    }
  }
  res.bracket_lo = a;
  res.bracket_hi = b;
  res.evaluations = static_cast<std::uint32_t>(samples.size());

  // The curve, sorted by alpha, repeats removed (first evaluation kept).
  std::stable_sort(samples.begin(), samples.end(),
                   [](const AlphaSample& x, const AlphaSample& y) { return x.alpha < y.alpha; });
  for (const AlphaSample& s : samples)
    if (res.curve.empty() || res.curve.back().alpha != s.alpha) res.curve.push_back(s);
  res.best_alpha = std::numeric_limits<double>::quiet_NaN();
  res.best_objective = std::numeric_limits<double>::quiet_NaN();
  double best = std::numeric_limits<double>::infinity();
  for (const AlphaSample& s : res.curve)
    if (score(s.objective) < best) {
      best = score(s.objective);
      res.best_alpha = s.alpha;
      res.best_objective = s.objective;
    }
  res.converged = any_finite && b - a <= o.tolerance && !std::isnan(res.best_objective);
  res.seconds = detail::seconds_since(t0);
  return res;
}

std::string to_json(const AlphaSearchResult& r) {
  using Json = nlohmann::ordered_json;
  const auto num = [](double x) -> Json {
    if (std::isnan(x)) return nullptr;
    if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
    return x;
  };
  Json j;
  j["objective"] = r.objective;
  j["interval"] = {num(r.lo), num(r.hi)};
  j["best"] = {{"alpha", num(r.best_alpha)}, {"objective", num(r.best_objective)}};
  j["evaluations"] = r.evaluations;
  j["converged"] = r.converged;
  j["bracket"] = {num(r.bracket_lo), num(r.bracket_hi)};
  j["seconds"] = r.seconds;
  Json curve = Json::array();
  for (const AlphaSample& s : r.curve) {
    Json e;
    e["alpha"] = num(s.alpha);
    e["objective"] = num(s.objective);
    if (!s.error.empty()) e["error"] = s.error;
    curve.push_back(e);
  }
  j["curve"] = curve;
  return j.dump(2);
}

}  // namespace isoparam
