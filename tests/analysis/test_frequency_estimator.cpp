// Matrix-pencil estimation of damped oscillation modes on synthetic signals.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include <Eigen/Dense>

#include "lbmlsm/analysis/breathing_modes.hpp"
#include "lbmlsm/analysis/frequency_estimator.hpp"
#include "lbmlsm/common/check.hpp"

namespace la = lbmlsm::analysis;

namespace {
const double kPi = std::acos(-1.0);

struct Mode {
  double omega, gamma, amplitude, phase;
};

struct Signal {
  std::vector<double> t, y;
};

Signal synthesize(int N, double dt, double offset, const std::vector<Mode>& modes, double noise,
                  unsigned seed = 12345, double t0 = 0.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  Signal s;
  for (int n = 0; n < N; ++n) {
    const double t = t0 + n * dt;
    double y = offset;
    for (const Mode& m : modes) {
      y += m.amplitude * std::exp(-m.gamma * (t - t0)) * std::cos(m.omega * (t - t0) + m.phase);
    }
    s.t.push_back(t);
    s.y.push_back(y + noise * normal(rng));
  }
  return s;
}

/// The estimated mode closest in frequency to omega.
const la::OscillationMode& closest(const la::FrequencyEstimate& e, double omega) {
  const la::OscillationMode* best = &e.modes.front();
  for (const auto& m : e.modes) {
    if (std::abs(m.angular_frequency - omega) < std::abs(best->angular_frequency - omega)) best = &m;
  }
  return *best;
}

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

/// Cramer-Rao lower bound on the standard deviation of omega_m for the model
/// y(t) = c + sum_m A_m exp(-gamma_m tau) cos(omega_m tau + phi_m), tau = t - t0, in white
/// Gaussian noise of standard deviation sigma: sqrt of the diagonal of the inverse Fisher
/// matrix J^T J / sigma^2, J the Jacobian over (A, phi, omega, gamma per mode; c). The bound any
/// unbiased estimator obeys; an efficient one (the matrix pencil at high SNR is close to it)
/// errs by a Gaussian of this standard deviation, so a fixed-seed realisation lies within
/// 3 sigma_CRB with probability 99.7 %.
std::vector<double> crb_omega(const Signal& s, const std::vector<Mode>& modes, double sigma,
                              int parameter_offset = 0) {
  const Eigen::Index P = 4 * static_cast<Eigen::Index>(modes.size()) + 1;
  Eigen::MatrixXd J(static_cast<Eigen::Index>(s.t.size()), P);
  for (std::size_t n = 0; n < s.t.size(); ++n) {
    const double tau = s.t[n] - s.t.front();
    for (std::size_t m = 0; m < modes.size(); ++m) {
      const Mode& q = modes[m];
      const double e = std::exp(-q.gamma * tau);
      const double c = std::cos(q.omega * tau + q.phase), sn = std::sin(q.omega * tau + q.phase);
      const Eigen::Index col = 4 * static_cast<Eigen::Index>(m);
      J(static_cast<Eigen::Index>(n), col) = e * c;                           // dA
      J(static_cast<Eigen::Index>(n), col + 1) = -q.amplitude * e * sn;       // dphi
      J(static_cast<Eigen::Index>(n), col + 2) = -q.amplitude * e * tau * sn;  // domega
      J(static_cast<Eigen::Index>(n), col + 3) = -q.amplitude * tau * e * c;   // dgamma
    }
    J(static_cast<Eigen::Index>(n), P - 1) = 1.0;  // offset
  }
  const Eigen::MatrixXd cov = (J.transpose() * J / (sigma * sigma)).inverse();
  std::vector<double> out;
  for (std::size_t m = 0; m < modes.size(); ++m) {
    const Eigen::Index i = 4 * static_cast<Eigen::Index>(m) + 2 + parameter_offset;
    out.push_back(std::sqrt(cov(i, i)));
  }
  return out;
}

/// The same bound for gamma_m.
std::vector<double> crb_gamma(const Signal& s, const std::vector<Mode>& modes, double sigma) {
  return crb_omega(s, modes, sigma, 1);
}
}  // namespace

TEST(FrequencyEstimator, SingleDampedSinusoidWithNoise) {
  // omega = 0.08 (the paper's Lamb frequency), gamma = 0.002, A = 1, noise sigma = 0.02,
  // 2000 samples (25 periods): omega within 3 Cramer-Rao standard deviations (sigma_CRB/omega
  // = 9.0e-5; measured error 3.1e-5 = 0.34 sigma_CRB), gamma within 3 sigma_CRB (3.6e-3
  // relative; measured 0.30 sigma_CRB).
  const Mode truth{0.08, 0.002, 1.0, 0.4};
  const Signal s = synthesize(2000, 1.0, 0.0, {truth}, 0.02);
  const auto e = la::estimate_modes(s.t, s.y);
  ASSERT_FALSE(e.modes.empty());
  const auto& m = la::dominant_mode(e);
  std::printf("single: omega %.8f (rel %.2e), gamma %.6f (rel %.2e), A %.5f, phase %.5f, "
              "%zu modes, residual %.5f, stride %d, order %d\n",
              m.angular_frequency, rel(m.angular_frequency, truth.omega), m.damping_rate,
              rel(m.damping_rate, truth.gamma), m.amplitude, m.phase, e.modes.size(),
              e.residual_rms, e.lag_stride, e.model_order);
  const double crb = crb_omega(s, {truth}, 0.02)[0];
  std::printf("single: Cramer-Rao sigma_omega/omega = %.2e; error = %.2f sigma_CRB\n",
              crb / truth.omega, std::abs(m.angular_frequency - truth.omega) / crb);
  EXPECT_LT(std::abs(m.angular_frequency - truth.omega), 3.0 * crb);
  const double crb_g = crb_gamma(s, {truth}, 0.02)[0];
  std::printf("  gamma: sigma_CRB/gamma = %.2e; error = %.2f sigma_CRB\n", crb_g / truth.gamma,
              std::abs(m.damping_rate - truth.gamma) / crb_g);
  EXPECT_LT(std::abs(m.damping_rate - truth.gamma), 3.0 * crb_g);
  EXPECT_NEAR(m.amplitude, 1.0, 0.01);
  EXPECT_NEAR(m.phase, 0.4, 0.01);
  EXPECT_NEAR(e.residual_rms, 0.02, 0.002);  // the fit leaves just the noise
  EXPECT_EQ(la::dominant_angular_frequency(e), m.angular_frequency);
}

TEST(FrequencyEstimator, TwoModesOfFig6AmplitudeRatios) {
  // The two lowest filled-shell branches of the paper's shell (R = 50, h = 10, rho_s = 11.25,
  // rho_f = 1, c_f = 1/sqrt 3) at c_s/c_f = 2.45 and 3.87, with the amplitude ratios of the
  // second to the first mode reported in Sec. III A (0.12 and 2.8), light damping, noise 1e-3:
  // both omega within 3 sigma_CRB (measured <= 1.98 sigma_CRB, i.e. <= 2.8e-5 relative).
  const double cf = 1.0 / std::sqrt(3.0);
  for (auto [ratio, amplitude_ratio] : {std::pair{2.45, 0.12}, std::pair{3.87, 2.8}}) {
    la::ShellParameters shell{50.0, 10.0, la::young_modulus_for_sound_speed(ratio * cf, 11.25),
                              11.25, 0.25};
    const auto w = la::filled_breathing_frequencies(shell, 1.0, cf, 2);
    const Mode m1{w[0], 2e-4, 1.0, 0.0};
    const Mode m2{w[1], 5e-4, amplitude_ratio, 1.0};
    const int N = static_cast<int>(std::ceil(12.0 * 2.0 * kPi / w[0]));  // 12 periods of mode 1
    const Signal s = synthesize(N, 1.0, 0.0, {m1, m2}, 1e-3);
    const auto e = la::estimate_modes(s.t, s.y);
    ASSERT_GE(e.modes.size(), 2u);
    const auto& e1 = closest(e, w[0]);
    const auto& e2 = closest(e, w[1]);
    std::printf("c_s/c_f %.2f: omega1 %.8f (true %.8f, rel %.1e), omega2 %.8f (true %.8f, "
                "rel %.1e), A2/A1 = %.4f, N = %d, modes %zu\n",
                ratio, e1.angular_frequency, w[0], rel(e1.angular_frequency, w[0]),
                e2.angular_frequency, w[1], rel(e2.angular_frequency, w[1]),
                e2.amplitude / e1.amplitude, N, e.modes.size());
    const auto crb = crb_omega(s, {m1, m2}, 1e-3);
    std::printf("  Cramer-Rao sigma_omega/omega = %.2e, %.2e; errors = %.2f, %.2f sigma_CRB\n",
                crb[0] / w[0], crb[1] / w[1], std::abs(e1.angular_frequency - w[0]) / crb[0],
                std::abs(e2.angular_frequency - w[1]) / crb[1]);
    EXPECT_LT(std::abs(e1.angular_frequency - w[0]), 3.0 * crb[0]);
    EXPECT_LT(std::abs(e2.angular_frequency - w[1]), 3.0 * crb[1]);
    EXPECT_NEAR(e2.amplitude / e1.amplitude, amplitude_ratio, 0.01 * amplitude_ratio);
    // The dominant mode is the one of larger amplitude.
    EXPECT_EQ(la::dominant_angular_frequency(e),
              amplitude_ratio > 1 ? e2.angular_frequency : e1.angular_frequency);
  }
}

TEST(FrequencyEstimator, StrongDampingAndOffset) {
  // gamma / omega = 0.2 (an overdamped-looking record, Fig. 5's eta_B = 40/6 regime), offset
  // 0.3, noise 1e-4, 8 periods: omega within 3 sigma_CRB (2.1e-5 relative; measured 1.2 sigma),
  // gamma within 3 sigma_CRB (9.2e-5 relative; measured 0.48 sigma), offset within 1e-4.
  const Mode truth{0.3, 0.06, 1.0, -0.7};
  const Signal s = synthesize(168, 1.0, 0.3, {truth}, 1e-4);
  const auto e = la::estimate_modes(s.t, s.y);
  const auto& m = la::dominant_mode(e);
  std::printf("strong damping: omega %.6f (rel %.1e), gamma %.6f (rel %.1e), offset %.6f\n",
              m.angular_frequency, rel(m.angular_frequency, 0.3), m.damping_rate,
              rel(m.damping_rate, 0.06), e.offset);
  const double crb = crb_omega(s, {truth}, 1e-4)[0];
  std::printf("  Cramer-Rao sigma_omega/omega = %.2e; error = %.2f sigma_CRB\n", crb / 0.3,
              std::abs(m.angular_frequency - 0.3) / crb);
  EXPECT_LT(std::abs(m.angular_frequency - 0.3), 3.0 * crb);
  const double crb_g = crb_gamma(s, {truth}, 1e-4)[0];
  std::printf("  gamma: sigma_CRB/gamma = %.2e; error = %.2f sigma_CRB\n", crb_g / 0.06,
              std::abs(m.damping_rate - 0.06) / crb_g);
  EXPECT_LT(std::abs(m.damping_rate - 0.06), 3.0 * crb_g);
  EXPECT_NEAR(e.offset, 0.3, 1e-4);
}

TEST(FrequencyEstimator, DominantModeCarriesMostOfTheRecordNotTheLargestStartAmplitude) {
  // The light shell's record (rho_s/rho_f = 0.1, R = 12, 480 steps; docs/validation.md "Light
  // shells"): a start-up transient at omega = 0.49 damped at 0.21 per step, amplitude 0.030,
  // beside the breathing mode at 0.221, damped at 0.017, amplitude 0.026. By amplitude the
  // transient would be "dominant"; by its mean square over the record (0.030^2 / (2 * 0.21 *
  // 480) against 0.026^2 * 0.061) it carries 35x less of the signal, so the breathing mode is.
  const Mode breathing{0.221, 0.017, 0.026, 0.2};
  const Mode transient{0.486, 0.21, 0.030, 0.1};
  const Signal s = synthesize(481, 1.0, 0.0, {breathing, transient}, 1e-6);
  const auto e = la::estimate_modes(s.t, s.y);
  ASSERT_GE(e.modes.size(), 2u);
  EXPECT_NEAR(closest(e, transient.omega).amplitude, transient.amplitude, 1e-3);
  EXPECT_GT(closest(e, transient.omega).amplitude, closest(e, breathing.omega).amplitude);
  EXPECT_NEAR(la::dominant_angular_frequency(e), breathing.omega, 1e-4 * breathing.omega);

  // With a slow drift of the mean radius as well (0.6 periods in the record; the R = 8 light
  // shell's fit had one at omega = 0.007): its mean square exceeds the breathing mode's, but
  // less than one period is a trend, not the oscillation, so the breathing mode stays dominant.
  const Mode trend{2 * kPi * 0.6 / 480.0, 0.0, 0.01, 0.3};
  const Signal d = synthesize(481, 1.0, 0.0, {breathing, transient, trend}, 1e-6);
  const auto f = la::estimate_modes(d.t, d.y);
  const auto& slow = closest(f, trend.omega);
  std::printf("with trend: %zu modes; slowest omega %.5f, amplitude %.4f\n", f.modes.size(),
              slow.angular_frequency, slow.amplitude);
  EXPECT_NEAR(slow.angular_frequency, trend.omega, 0.1 * trend.omega);  // fitted as oscillating
  EXPECT_GT(la::record_mean_square(slow, f.duration),
            la::record_mean_square(closest(f, breathing.omega), f.duration));
  EXPECT_NEAR(la::dominant_angular_frequency(f), breathing.omega, 1e-4 * breathing.omega);
}

TEST(FrequencyEstimator, RecordMeanSquareIsTheEnvelopesMeanSquare) {
  // (1/T) int_0^T (A e^{-gamma t})^2 dt against the trapezoidal rule on 1e6 intervals (relative
  // error h^2/12 with h = 2 gamma T / 1e6, at most 3.4e-9 here; bound 1e-8), for decaying,
  // undamped and growing modes.
  for (double gamma : {0.21, 1e-3, 1e-15, 0.0, -2e-3}) {
    la::OscillationMode m{};
    m.angular_frequency = 0.3;
    m.damping_rate = gamma;
    m.amplitude = 0.7;
    const double T = 480.0;
    const int n = 1000000;
    double sum = 0.0;
    for (int k = 0; k <= n; ++k) {
      const double v = m.amplitude * std::exp(-gamma * T * k / n);
      sum += (k == 0 || k == n ? 0.5 : 1.0) * v * v;
    }
    const double reference = sum / n;
    EXPECT_NEAR(la::record_mean_square(m, T), reference, 1e-8 * reference) << gamma;
  }
}

TEST(FrequencyEstimator, UnitSamplingOverFewPeriods) {
  // dt = 1 over 5, 10 and 25 periods (period 20 samples), mild damping, noise 1e-3, offset:
  // omega and gamma within 3 sigma_CRB (measured omega 0.75, 1.09, 0.05 and gamma 0.15, 0.36,
  // 0.82 sigma_CRB).
  for (int periods : {5, 10, 25}) {
    const Mode truth{2 * kPi / 20.0, 0.01, 0.5, 2.0};
    const Signal s = synthesize(periods * 20, 1.0, -1.0, {truth}, 1e-3, 7u + periods);
    const auto e = la::estimate_modes(s.t, s.y);
    const auto& m = la::dominant_mode(e);
    std::printf("%d periods: omega rel %.2e, gamma rel %.2e, offset %.6f\n", periods,
                rel(m.angular_frequency, truth.omega), rel(m.damping_rate, truth.gamma),
                e.offset);
    const double crb = crb_omega(s, {truth}, 1e-3)[0];
    std::printf("  Cramer-Rao sigma_omega/omega = %.2e; error = %.2f sigma_CRB\n",
                crb / truth.omega, std::abs(m.angular_frequency - truth.omega) / crb);
    EXPECT_LT(std::abs(m.angular_frequency - truth.omega), 3.0 * crb) << periods;
    const double crb_g = crb_gamma(s, {truth}, 1e-3)[0];
    std::printf("  gamma: sigma_CRB/gamma = %.2e; error = %.2f sigma_CRB\n", crb_g / truth.gamma,
                std::abs(m.damping_rate - truth.gamma) / crb_g);
    EXPECT_LT(std::abs(m.damping_rate - truth.gamma), 3.0 * crb_g) << periods;
    EXPECT_NEAR(e.offset, -1.0, 1e-3) << periods;
  }
}

TEST(FrequencyEstimator, DenseSamplingWithWeakHigherModeIsNotAliased) {
  // 20000 samples, 16 periods of omega = 0.005 per step, plus a weak mode at 7 x the frequency
  // (amplitude 0.05) and time axis starting at t0 = 100 with dt = 0.5. The lag stride chosen
  // from the periodogram must keep the higher mode, and the run must stay fast.
  const double dt = 0.5;
  const Mode m1{0.01, 1e-5, 1.0, 0.3};
  const Mode m2{0.07, 4e-5, 0.05, -1.2};
  const Signal s = synthesize(20000, dt, 0.2, {m1, m2}, 1e-3, 99u, 100.0);
  const auto start = std::chrono::steady_clock::now();
  const auto e = la::estimate_modes(s.t, s.y);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_GE(e.modes.size(), 2u);
  const auto& e1 = closest(e, m1.omega);
  const auto& e2 = closest(e, m2.omega);
  std::printf("dense: stride %d, omega1 rel %.1e, omega2 rel %.1e, A2 %.5f, phase2 %.4f, "
              "%.3f s\n",
              e.lag_stride, rel(e1.angular_frequency, m1.omega), rel(e2.angular_frequency, m2.omega),
              e2.amplitude, e2.phase, seconds);
  EXPECT_GT(e.lag_stride, 1);
  EXPECT_LT(e.lag_stride * m2.omega * dt, kPi / 2);
  EXPECT_LT(rel(e1.angular_frequency, m1.omega), 1e-5);
  EXPECT_LT(rel(e2.angular_frequency, m2.omega), 1e-4);
  EXPECT_NEAR(e2.amplitude, 0.05, 1e-3);
  EXPECT_NEAR(e2.phase, -1.2, 0.02);  // phases refer to t0 = time.front()
  EXPECT_NEAR(la::evaluate_model(e, 1234.5), s.y[(1234.5 - 100.0) / dt], 5e-3);
  EXPECT_LT(seconds, 2.0);
}

TEST(FrequencyEstimator, NoiseFreeRecoveryIsExact) {
  // Three modes and an offset without noise: frequencies to 1e-9 relative.
  const std::vector<Mode> truth{{0.11, 0.001, 1.0, 0.1}, {0.37, 0.004, 0.3, 2.0},
                                {0.05, 0.0, 0.2, -1.0}};
  const Signal s = synthesize(1500, 1.0, 5.0, truth, 0.0);
  const auto e = la::estimate_modes(s.t, s.y);
  ASSERT_EQ(e.modes.size(), 3u);
  for (const Mode& m : truth) {
    const auto& f = closest(e, m.omega);
    EXPECT_LT(rel(f.angular_frequency, m.omega), 1e-9);
    EXPECT_NEAR(f.damping_rate, m.gamma, 1e-9);
    EXPECT_NEAR(f.amplitude, m.amplitude, 1e-8);
  }
  EXPECT_NEAR(e.modes[0].amplitude, 1.0, 1e-8);  // sorted by amplitude
  EXPECT_NEAR(e.offset, 5.0, 1e-8);
  EXPECT_LT(e.residual_rms, 1e-9);
}

TEST(FrequencyEstimator, NoiseAloneGivesNoModeAndWeakModesAreFound) {
  // White noise alone: no oscillating mode passes the significance test (checked on 20 seeds;
  // 0 of 300 seeds in an off-line Monte Carlo at N = 100, 500, 2000).
  for (unsigned seed = 0; seed < 20; ++seed) {
    const Signal s = synthesize(1000, 1.0, 0.0, {}, 1.0, 1000u + seed);
    const auto e = la::estimate_modes(s.t, s.y);
    for (const auto& m : e.modes) EXPECT_EQ(m.angular_frequency, 0.0) << seed;
  }
  // A decaying mode with initial amplitude equal to the noise sigma (A = 0.1, sigma = 0.1,
  // gamma = 0.001, N = 2000) is found within 1 % on 10 of 10 seeds.
  int found = 0;
  for (unsigned seed = 0; seed < 10; ++seed) {
    const Signal s = synthesize(2000, 1.0, 0.0, {{0.08, 0.001, 0.1, 0.0}}, 0.1, 5000u + seed);
    const auto e = la::estimate_modes(s.t, s.y);
    if (!e.modes.empty() && e.modes[0].angular_frequency > 0 &&
        rel(la::dominant_angular_frequency(e), 0.08) < 0.01) {
      ++found;
    }
  }
  EXPECT_EQ(found, 10);
  // max_modes = 1 on two modes keeps the stronger one, which is still estimated well.
  const Signal s = synthesize(3000, 1.0, 0.0, {{0.05, 0.0, 1.0, 0.0}, {0.13, 0.0, 0.3, 0.5}}, 1e-3);
  const auto e = la::estimate_modes(s.t, s.y, 1);
  ASSERT_EQ(e.modes.size(), 1u);
  EXPECT_LT(rel(e.modes[0].angular_frequency, 0.05), 1e-4);
}

TEST(FrequencyEstimator, RefusesBadInput) {
  const Mode m{2 * kPi / 40.0, 0.0, 1.0, 0.0};
  // Too few samples.
  Signal s = synthesize(15, 1.0, 0.0, {m}, 0.0);
  EXPECT_THROW(la::estimate_modes(s.t, s.y), lbmlsm::Error);
  // Too short: 1.5 periods of the only oscillation.
  s = synthesize(60, 1.0, 0.0, {m}, 1e-3);
  try {
    la::estimate_modes(s.t, s.y);
    ADD_FAILURE() << "1.5 periods accepted";
  } catch (const lbmlsm::Error& error) {
    std::printf("refusal: %s\n", error.what());
    EXPECT_NE(std::string(error.what()).find("periods"), std::string::npos);
  }
  // 3.5 periods are accepted.
  s = synthesize(140, 1.0, 0.0, {m}, 1e-3);
  EXPECT_NEAR(la::dominant_angular_frequency(la::estimate_modes(s.t, s.y)), m.omega, 1e-3 * m.omega);
  // Non-uniform sampling, mismatched sizes, non-finite values.
  s = synthesize(200, 1.0, 0.0, {m}, 0.0);
  s.t[100] += 0.01;
  EXPECT_THROW(la::estimate_modes(s.t, s.y), lbmlsm::Error);
  s = synthesize(200, 1.0, 0.0, {m}, 0.0);
  s.y.pop_back();
  EXPECT_THROW(la::estimate_modes(s.t, s.y), lbmlsm::Error);
  s = synthesize(200, 1.0, 0.0, {m}, 0.0);
  s.y[3] = std::nan("");
  EXPECT_THROW(la::estimate_modes(s.t, s.y), lbmlsm::Error);
  // A constant has no oscillating mode.
  std::vector<double> t(100), y(100, 2.0);
  for (int i = 0; i < 100; ++i) t[i] = i;
  const auto e = la::estimate_modes(t, y);
  EXPECT_TRUE(e.modes.empty());
  EXPECT_EQ(e.offset, 2.0);
  EXPECT_THROW(la::dominant_angular_frequency(e), lbmlsm::Error);
}
