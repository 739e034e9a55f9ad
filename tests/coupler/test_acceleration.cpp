// The accelerations of implicit coupling (coupler/src/acceleration) on small fixed-point
// problems whose answers are known in closed form: a scalar linear map (Aitken's factor by hand)
// and a linear map in R^m (IQN-ILS's finite termination).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "lbmlsm/acceleration/aitken_acceleration.hpp"
#include "lbmlsm/acceleration/iqn_ils_acceleration.hpp"

namespace lbmlsm::acceleration {
namespace {

/// H(x) = A x + b, A row-major m x m.
struct LinearMap {
  int m;
  std::vector<double> a, b;
  std::vector<double> operator()(const std::vector<double>& x) const {
    std::vector<double> y(b);
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < m; ++j) y[i] += a[i * m + j] * x[j];
    return y;
  }
  /// The fixed point x = (I − A)⁻¹ b, by Gaussian elimination with partial pivoting.
  std::vector<double> fixed_point() const {
    std::vector<double> M(static_cast<std::size_t>(m * m)), x(b);
    for (int i = 0; i < m * m; ++i) M[i] = (i / m == i % m ? 1.0 : 0.0) - a[i];
    for (int c = 0; c < m; ++c) {
      int p = c;
      for (int r = c + 1; r < m; ++r)
        if (std::abs(M[r * m + c]) > std::abs(M[p * m + c])) p = r;
      for (int k = 0; k < m; ++k) std::swap(M[c * m + k], M[p * m + k]);
      std::swap(x[c], x[p]);
      for (int r = c + 1; r < m; ++r) {
        const double f = M[r * m + c] / M[c * m + c];
        for (int k = c; k < m; ++k) M[r * m + k] -= f * M[c * m + k];
        x[r] -= f * x[c];
      }
    }
    for (int c = m - 1; c >= 0; --c) {
      for (int k = c + 1; k < m; ++k) x[c] -= M[c * m + k] * x[k];
      x[c] /= M[c * m + c];
    }
    return x;
  }
};

/// A map whose plain iteration diverges (spectral radius > 1), like the added-mass coupling of
/// a light shell: A = −2 I + a random perturbation of size 0.5.
LinearMap divergent_map(int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  LinearMap h{m, std::vector<double>(static_cast<std::size_t>(m * m)), std::vector<double>(m)};
  for (int i = 0; i < m * m; ++i) h.a[i] = (i / m == i % m ? -2.0 : 0.0) + u(rng) / m;
  for (int i = 0; i < m; ++i) h.b[i] = u(rng) + 1.0;
  return h;
}

double distance(const std::vector<double>& x, const std::vector<double>& y) {
  double d = 0, s = 0;
  for (std::size_t i = 0; i < x.size(); ++i) d += (x[i] - y[i]) * (x[i] - y[i]), s += y[i] * y[i];
  return std::sqrt(d / s);
}

/// Runs one step of the iteration from x (updated in place) until the relative residual is
/// below tol; returns the iterations taken (the first evaluation counts as 1).
int iterate(InterfaceAcceleration& accel, const LinearMap& h, std::vector<double>& x, double tol, int max) {
  const std::size_t n = x.size();
  std::vector<double> next(n);
  for (int k = 0; k < max; ++k) {
    const std::vector<double> out = h(x);
    if (relative_residual(x.data(), out.data(), n) <= tol) {
      accel.end_step(k, x.data(), out.data(), n);
      return k + 1;
    }
    accel.next_input(k, x.data(), out.data(), next.data(), n);
    x.swap(next);
  }
  return max + 1;
}

TEST(RelativeResidual, IsTheNormOfTheDifferenceOverTheOutput) {
  const double in[2] = {1, 1}, out[2] = {4, 5};  // |(3, 4)| / |(4, 5)| = 5 / sqrt(41)
  EXPECT_DOUBLE_EQ(relative_residual(in, out, 2), 5 / std::sqrt(41.0));
  EXPECT_EQ(relative_residual(out, out, 2), 0.0);
  const double zero[2] = {0, 0};
  EXPECT_TRUE(std::isinf(relative_residual(in, zero, 2)));
}

// H(x) = −2x + 3 (plain iteration diverges: |H'| = 2, the added-mass ratio of a very light
// shell). From x0 = 0 with omega_init = 0.5, by hand: r0 = 3, x1 = 1.5, H(x1) = 0, r1 = −1.5,
// omega1 = −0.5 · r0 (r1 − r0) / (r1 − r0)² = −0.5 · 3 · (−4.5) / 20.25 = 1/3, and
// x2 = 1.5 + (1/3)(−1.5) = 1 = the fixed point (Aitken on a scalar linear map is the secant
// method, omega = 1/(1 − H')).
TEST(AitkenAcceleration, FactorMatchesTheHandComputationAndHitsTheFixedPoint) {
  AitkenAcceleration aitken(0.5);
  const LinearMap h{1, {-2.0}, {3.0}};
  std::vector<double> x{0.0}, next(1);
  std::vector<double> out = h(x);
  aitken.next_input(0, x.data(), out.data(), next.data(), 1);
  EXPECT_EQ(aitken.omega(), 0.5);
  EXPECT_EQ(next[0], 1.5);
  x = next;
  out = h(x);
  EXPECT_EQ(out[0], 0.0);
  aitken.next_input(1, x.data(), out.data(), next.data(), 1);
  EXPECT_NEAR(aitken.omega(), 1.0 / 3.0, 1e-15);
  EXPECT_NEAR(next[0], 1.0, 1e-15);
  aitken.end_step(1, x.data(), out.data(), 1);
  // The next step starts from sign(omega) min(omega_init, |omega|) = 1/3.
  x = {5.0};
  out = h(x);
  aitken.next_input(0, x.data(), out.data(), next.data(), 1);
  EXPECT_NEAR(aitken.omega(), 1.0 / 3.0, 1e-15);
  EXPECT_NEAR(next[0], 1.0, 1e-14);  // the carried factor is exact for this map
  // A restored state continues with the same factor.
  AitkenAcceleration restored(0.5);
  restored.restore_state(aitken.saved_state());
  EXPECT_EQ(restored.omega(), aitken.omega());
}

// On a divergent linear map in R^6 Aitken still converges (its factor adapts), but needs more
// iterations than IQN-ILS: the comparison the light shells show.
TEST(AitkenAcceleration, ConvergesOnADivergentLinearMap) {
  const LinearMap h = divergent_map(6, 7);
  AitkenAcceleration aitken(0.5);
  std::vector<double> x(6, 0.0);
  const int iterations = iterate(aitken, h, x, 1e-10, 200);
  EXPECT_LE(iterations, 200);
  EXPECT_LT(distance(x, h.fixed_point()), 1e-9);
}

// IQN-ILS on H(x) = A x + b in R^m: its columns span a Krylov space that grows by one per
// iteration, so the residual vanishes (to round-off) after at most m + 1 evaluations — the
// finite termination of GMRES, to which IQN-ILS is equivalent on linear problems.
TEST(IqnIlsAcceleration, ConvergesInAtMostMPlusOneIterationsOnALinearMap) {
  for (int m : {1, 3, 6, 10}) {
    SCOPED_TRACE(m);
    const LinearMap h = divergent_map(m, 11u + static_cast<unsigned>(m));
    IqnIlsAcceleration iqn(0.5, 0);
    std::vector<double> x(static_cast<std::size_t>(m), 0.0);
    // m + 1 updates: the (m + 2)-th evaluation sees the fixed point.
    const int iterations = iterate(iqn, h, x, 1e-10, m + 2);
    EXPECT_LE(iterations, m + 2);
    EXPECT_LT(distance(x, h.fixed_point()), 1e-9);
  }
}

// With reuse = 1 the columns of a step that spanned R^m make the inverse Jacobian exact, so the
// next step (another b, another start) needs a single quasi-Newton update; without reuse it
// starts again from under-relaxation. The saved state carries the columns across a restart.
TEST(IqnIlsAcceleration, ReusedColumnsSolveTheNextStepInOneUpdate) {
  const int m = 5;
  LinearMap h = divergent_map(m, 3);
  IqnIlsAcceleration reuse(0.5, 1), fresh(0.5, 0);
  std::vector<double> x(m, 0.0), y(m, 0.0);
  iterate(reuse, h, x, 1e-12, 50);
  iterate(fresh, h, y, 1e-12, 50);
  for (int i = 0; i < m; ++i) h.b[i] *= -1.5;  // the next step's map: same Jacobian
  IqnIlsAcceleration restored(0.5, 1);
  restored.restore_state(reuse.saved_state());
  std::vector<double> z = x;
  EXPECT_EQ(iterate(reuse, h, x, 1e-9, 50), 2);  // evaluation, one update, converged evaluation
  EXPECT_EQ(iterate(restored, h, z, 1e-9, 50), 2);
  EXPECT_EQ(x, z);  // bit for bit after the restore
  EXPECT_GT(iterate(fresh, h, y, 1e-9, 50), 2);
  EXPECT_LT(distance(x, h.fixed_point()), 1e-8);
}

}  // namespace
}  // namespace lbmlsm::acceleration
