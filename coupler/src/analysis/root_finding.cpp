/// @file root_finding.cpp
/// Sign-change scan and Brent's method. See root_finding.hpp.
#include "lbmlsm/analysis/root_finding.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::analysis {

namespace {
constexpr double kEps = std::numeric_limits<double>::epsilon();

int sign_of(double v) { return (v > 0.0) - (v < 0.0); }

/// Golden-section search for the minimum of g = sigma * f on [lo, hi]. Returns an abscissa at
/// which g <= 0 if one is met (so f changes sign), otherwise NaN. Stops early on success.
double find_sign_reversal(const std::function<double(double)>& f, double sigma, double lo,
                          double hi) {
  const double inv_phi = (std::sqrt(5.0) - 1.0) / 2.0;
  double a = lo;
  double b = hi;
  double c = b - inv_phi * (b - a);
  double d = a + inv_phi * (b - a);
  double fc = sigma * f(c);
  double fd = sigma * f(d);
  for (int it = 0; it < 200; ++it) {
    if (fc <= 0.0) return c;
    if (fd <= 0.0) return d;
    if (b - a <= 4.0 * kEps * std::max(std::abs(a), std::abs(b))) break;
    if (fc < fd) {
      b = d;
      d = c;
      fd = fc;
      c = b - inv_phi * (b - a);
      fc = sigma * f(c);
    } else {
      a = c;
      c = d;
      fc = fd;
      d = a + inv_phi * (b - a);
      fd = sigma * f(d);
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}
}  // namespace

double brent_root(const std::function<double(double)>& f, RootBracket bracket,
                  double relative_tolerance, double absolute_tolerance) {
  double a = bracket.lower;
  double b = bracket.upper;
  double fa = f(a);
  double fb = f(b);
  if (fa == 0.0) return a;
  if (fb == 0.0) return b;
  LBMLSM_CHECK(sign_of(fa) != sign_of(fb) && std::isfinite(fa) && std::isfinite(fb),
               "brent_root: [" << a << ", " << b << "] does not bracket a root (f = " << fa
                               << ", " << fb << ")");
  double c = a;
  double fc = fa;
  double d = b - a;
  double e = d;
  for (int it = 0; it < 500; ++it) {
    if (sign_of(fb) == sign_of(fc)) {
      c = a;
      fc = fa;
      d = b - a;
      e = d;
    }
    if (std::abs(fc) < std::abs(fb)) {
      a = b;
      b = c;
      c = a;
      fa = fb;
      fb = fc;
      fc = fa;
    }
    const double tol =
        2.0 * kEps * std::abs(b) + 0.5 * (relative_tolerance * std::abs(b) + absolute_tolerance);
    const double m = 0.5 * (c - b);
    if (std::abs(m) <= tol || fb == 0.0) return b;
    if (std::abs(e) >= tol && std::abs(fa) > std::abs(fb)) {
      // Inverse quadratic interpolation (or secant when a == c).
      double p;
      double q;
      const double s = fb / fa;
      if (a == c) {
        p = 2.0 * m * s;
        q = 1.0 - s;
      } else {
        const double qa = fa / fc;
        const double r = fb / fc;
        p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
        q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
      }
      if (p > 0.0) {
        q = -q;
      } else {
        p = -p;
      }
      if (2.0 * p < std::min(3.0 * m * q - std::abs(tol * q), std::abs(e * q))) {
        e = d;
        d = p / q;
      } else {
        d = m;  // bisection
        e = m;
      }
    } else {
      d = m;
      e = m;
    }
    a = b;
    fa = fb;
    b += (std::abs(d) > tol) ? d : (m > 0.0 ? tol : -tol);
    fb = f(b);
  }
  LBMLSM_ASSERT(false);  // Brent converges in far fewer than 500 iterations
  return b;
}

std::vector<double> scan_for_roots(const std::function<double(double)>& f, int count,
                                   const GridStep& step, const RootScanOptions& options) {
  LBMLSM_CHECK(count >= 1, "scan_for_roots: count = " << count << " must be positive");
  LBMLSM_CHECK(options.stop > options.start,
               "scan_for_roots: empty range [" << options.start << ", " << options.stop << "]");
  std::vector<double> roots;
  auto refine = [&](double lo, double hi) {
    roots.push_back(brent_root(f, {lo, hi}, options.relative_tolerance));
  };

  // Sliding window of the last three grid points.
  double x0 = options.start;
  double f0 = f(x0);
  LBMLSM_CHECK(std::isfinite(f0), "scan_for_roots: f(" << x0 << ") is not finite");
  double x1 = x0 + step(x0);
  double f1 = f(x1);
  if (f0 == 0.0) {
    roots.push_back(x0);
  } else if (f1 != 0.0 && sign_of(f0) != sign_of(f1)) {
    refine(x0, x1);
  }
  while (static_cast<int>(roots.size()) < count) {
    LBMLSM_CHECK(x1 <= options.stop, "scan_for_roots: found only "
                                         << roots.size() << " of " << count
                                         << " roots below " << options.stop);
    LBMLSM_CHECK(std::isfinite(f1), "scan_for_roots: f(" << x1 << ") is not finite");
    const double h = step(x1);
    LBMLSM_ASSERT(h > 0.0);
    const double x2 = x1 + h;
    const double f2 = f(x2);
    if (f1 == 0.0) {
      roots.push_back(x1);
    } else if (sign_of(f1) != sign_of(f2) && f2 != 0.0) {
      refine(x1, x2);
    } else if (options.check_close_pairs && f0 != 0.0 && sign_of(f0) == sign_of(f1) &&
               sign_of(f1) == sign_of(f2) && std::abs(f1) < std::abs(f0) &&
               std::abs(f1) <= std::abs(f2)) {
      // Local minimum of |f| with no sign change: is there a hidden pair of roots in (x0, x2)?
      const double xr = find_sign_reversal(f, sign_of(f1), x0, x2);
      if (std::isfinite(xr)) {
        if (sign_of(f(xr)) == 0) {
          roots.push_back(xr);  // (an exact double root; recorded once)
        } else {
          refine(x0, xr);
          if (static_cast<int>(roots.size()) < count) refine(xr, x2);
        }
      }
    }
    x0 = x1;
    f0 = f1;
    x1 = x2;
    f1 = f2;
  }
  std::sort(roots.begin(), roots.end());
  roots.resize(static_cast<std::size_t>(count));
  return roots;
}

}  // namespace lbmlsm::analysis
