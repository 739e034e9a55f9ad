#pragma once
/// @file root_finding.hpp
/// One-dimensional root finding for the characteristic equations of Appendix B
/// (Eqs. B22, B23, B27, B29, B30): a sign-change scan on a grid followed by Brent's method.
///
/// The scan is made safe against pairs of roots that fall into one grid cell (which leave no
/// sign change) by a local check: wherever the sampled |f| has a local minimum without a sign
/// change, the minimum of sign(f) f over the two adjacent cells is searched by golden-section;
/// if it reaches the other sign, the cell pair is split into two brackets.
#include <functional>
#include <vector>

namespace lbmlsm::analysis {

/// A bracket [lower, upper] with f(lower) and f(upper) of opposite sign (or one of them zero).
struct RootBracket {
  double lower;
  double upper;
};

/// Brent's method (Brent 1973, "zeroin"): the root of f in a sign-changing bracket, to an
/// absolute tolerance of 2 eps |x| + relative_tolerance |x| / 2 (plus absolute_tolerance).
/// Throws lbmlsm::Error if f(lower), f(upper) do not bracket a root.
double brent_root(const std::function<double(double)>& f, RootBracket bracket,
                  double relative_tolerance = 1e-14, double absolute_tolerance = 0.0);

/// Grid spacing as a function of the abscissa for scan_for_roots().
using GridStep = std::function<double(double)>;

/// Options for scan_for_roots().
struct RootScanOptions {
  double start = 0.0;              ///< first grid point (the scan never evaluates f below it)
  double stop = 0.0;               ///< give up (LBMLSM_CHECK) beyond this abscissa
  double relative_tolerance = 1e-14;  ///< passed to brent_root()
  bool check_close_pairs = true;   ///< golden-section check at local minima of |f|
};

/// The lowest `count` roots of f above options.start, in increasing order: f is sampled at
/// x_{i+1} = x_i + step(x_i), every sign change (and every close pair found by the local-minimum
/// check) is refined with brent_root(). Throws lbmlsm::Error if fewer than `count` roots are
/// found before options.stop.
std::vector<double> scan_for_roots(const std::function<double(double)>& f, int count,
                                   const GridStep& step, const RootScanOptions& options);

}  // namespace lbmlsm::analysis
