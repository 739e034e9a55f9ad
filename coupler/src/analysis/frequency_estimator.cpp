/// @file frequency_estimator.cpp
/// Matrix-pencil estimation of damped oscillation modes with Levenberg-Marquardt polishing.
/// See frequency_estimator.hpp.
#include "lbmlsm/analysis/frequency_estimator.hpp"

// GCC 12 with -march=native on AVX-512 hosts reports a false -Wmaybe-uninitialized inside
// avx512fintrin.h when Eigen's GEMM kernels are inlined (a known GCC 12 false positive on the
// _mm512_undefined_* intrinsics, cf. GCC PR 105593); it is not in this file's code.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ == 12
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::analysis {

namespace {
constexpr double kPi = std::numbers::pi;
using Complex = std::complex<double>;

// ---------------------------------------------------------------------------------------------
// Periodogram and the choice of the lag stride D.

/// In-place iterative radix-2 FFT (size a power of two), exp(-2 pi i k n / size) convention.
void fft_in_place(std::vector<Complex>& a) {
  const std::size_t n = a.size();
  for (std::size_t i = 1, j = 0; i < n; ++i) {
    std::size_t bit = n >> 1;
    for (; (j & bit) != 0; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  std::vector<Complex> twiddle(n / 2);
  for (std::size_t k = 0; k < n / 2; ++k) {
    twiddle[k] = std::polar(1.0, -2.0 * kPi * static_cast<double>(k) / static_cast<double>(n));
  }
  for (std::size_t len = 2; len <= n; len <<= 1) {
    const std::size_t half = len / 2;
    const std::size_t stride = n / len;
    for (std::size_t i = 0; i < n; i += len) {
      for (std::size_t j = 0; j < half; ++j) {
        const Complex v = a[i + j + half] * twiddle[j * stride];
        a[i + j + half] = a[i + j] - v;
        a[i + j] += v;
      }
    }
  }
}

struct SpectrumSummary {
  int lag_stride = 1;         ///< D
  double peak_theta = 0.0;    ///< frequency of the strongest bin, rad per sample (0: none)
};

/// Hann-windowed periodogram of u (zero-padded to a power of two). The lag stride D: the
/// highest bin that is significant (power above max(1e-8 x peak, 30 x median), i.e. above the
/// leakage and noise floors) must stay below pi/4 rad per stride, so that no mode visible in the
/// data can alias in the pencil; if no bin is significant (white noise), D = 1. The strongest
/// bin (parabolic interpolation in log power) is returned as a fallback candidate frequency.
SpectrumSummary analyse_spectrum(const std::vector<double>& u, int max_stride) {
  SpectrumSummary summary;
  const std::size_t N = u.size();
  std::size_t nfft = 1;
  while (nfft < N) nfft <<= 1;
  std::vector<Complex> a(nfft, Complex(0.0, 0.0));
  for (std::size_t n = 0; n < N; ++n) {
    const double w =
        0.5 * (1.0 - std::cos(2.0 * kPi * static_cast<double>(n) / static_cast<double>(N - 1)));
    a[n] = u[n] * w;
  }
  fft_in_place(a);
  const std::size_t bins = nfft / 2;  // power[k - 1] for k = 1 .. nfft/2
  std::vector<double> power(bins);
  for (std::size_t k = 1; k <= bins; ++k) power[k - 1] = std::norm(a[k]);
  const auto peak_it = std::max_element(power.begin(), power.end());
  const double peak = *peak_it;
  if (!(peak > 0.0)) return summary;
  const double bin_theta = 2.0 * kPi / static_cast<double>(nfft);
  {
    const std::size_t i = static_cast<std::size_t>(peak_it - power.begin());
    double shift = 0.0;
    if (i > 0 && i + 1 < bins && power[i - 1] > 0.0 && power[i + 1] > 0.0) {
      const double l = std::log(power[i - 1]);
      const double c = std::log(power[i]);
      const double r = std::log(power[i + 1]);
      const double curvature = l - 2.0 * c + r;
      if (curvature < 0.0) shift = std::clamp(0.5 * (l - r) / curvature, -0.5, 0.5);
    }
    summary.peak_theta = (static_cast<double>(i + 1) + shift) * bin_theta;
  }
  std::vector<double> sorted = power;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(bins / 2),
                   sorted.end());
  const double median = sorted[bins / 2];
  const double threshold = std::max(1e-8 * peak, 30.0 * median);
  std::size_t kmax = 0;
  for (std::size_t k = bins; k >= 1; --k) {
    if (power[k - 1] > threshold) {
      kmax = k;
      break;
    }
  }
  if (kmax == 0) return summary;  // nothing above the noise floor: no band limit known, D = 1
  // One bin of margin; theta in rad per sample.
  const double theta_max = static_cast<double>(kmax + 1) * bin_theta;
  const int stride = static_cast<int>(std::floor(0.25 * kPi / theta_max));
  summary.lag_stride = std::clamp(stride, 1, std::max(1, max_stride));
  return summary;
}

// ---------------------------------------------------------------------------------------------
// Matrix pencil on the strided Hankel matrix.

struct PencilResult {
  std::vector<Complex> poles;  // z_k for one stride D
  int order = 0;
};

PencilResult matrix_pencil(const std::vector<double>& u, int D, int max_order,
                           const EstimatorOptions& options) {
  const int N = static_cast<int>(u.size());
  const int n_strided = (N - 1) / D + 1;
  int L = std::min(options.max_pencil_columns, n_strided / 3);
  L = std::max(L, 2);
  const int K = N - L * D;  // rows
  LBMLSM_ASSERT(K >= L + 1);
  const int M_cap = std::max(1, std::min(max_order, L - 1));

  // Gram matrix G = H^T H of H(n, j) = u[n + j D], n < K, j <= L, from prefix sums of the lag
  // products: G(i, i + l) = sum_{n = iD}^{iD + K - 1} u[n] u[n + l D]; O(N L).
  Eigen::MatrixXd G(L + 1, L + 1);
  std::vector<long double> prefix(static_cast<std::size_t>(N) + 1);
  for (int l = 0; l <= L; ++l) {
    const int len = N - l * D;
    prefix[0] = 0.0L;
    for (int n = 0; n < len; ++n) {
      prefix[n + 1] = prefix[n] + static_cast<long double>(u[n]) * u[n + l * D];
    }
    for (int i = 0; i + l <= L; ++i) {
      const double g = static_cast<double>(prefix[i * D + K] - prefix[i * D]);
      G(i, i + l) = g;
      G(i + l, i) = g;
    }
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(G);
  LBMLSM_CHECK(eig.info() == Eigen::Success, "estimate_modes: eigen-decomposition failed");
  // Singular values of H, descending.
  std::vector<double> sv(static_cast<std::size_t>(L) + 1);
  for (int k = 0; k <= L; ++k) sv[k] = std::sqrt(std::max(eig.eigenvalues()(L - k), 0.0));
  double noise = 0.0;
  if (L + 1 - M_cap >= 3) {
    std::vector<double> tail(sv.begin() + M_cap, sv.end());
    std::nth_element(tail.begin(), tail.begin() + static_cast<std::ptrdiff_t>(tail.size() / 2),
                     tail.end());
    noise = tail[tail.size() / 2];
  }
  const double threshold =
      std::max(options.singular_value_tolerance * sv[0], options.noise_factor * noise);
  int M = 0;
  while (M < M_cap && sv[M] > threshold) ++M;
  M = std::max(M, 1);

  // Shift invariance of the signal subspace: V2 = V1 Phi, eigenvalues of Phi = z_k^D.
  Eigen::MatrixXd Vs(L + 1, M);
  for (int k = 0; k < M; ++k) Vs.col(k) = eig.eigenvectors().col(L - k);
  const Eigen::MatrixXd V1 = Vs.topRows(L);
  const Eigen::MatrixXd V2 = Vs.bottomRows(L);
  const Eigen::MatrixXd Phi = V1.colPivHouseholderQr().solve(V2);
  Eigen::EigenSolver<Eigen::MatrixXd> pencil(Phi, false);
  PencilResult result;
  result.order = M;
  for (int k = 0; k < M; ++k) result.poles.push_back(pencil.eigenvalues()(k));
  return result;
}

// ---------------------------------------------------------------------------------------------
// Real model: u[n] ~ c0 + sum_k exp(-delta_k tau) (c_k cos(theta_k tau) + d_k sin(theta_k tau)),
// tau = n / scale_n (so that theta, delta here are per record length: conditioning).

struct ModelMode {
  bool oscillating;
  double c;
  double d;      // unused (0) for a real exponential
  double delta;  // decay per unit tau
  double theta;  // angular frequency per unit tau (0 for a real exponential)
};

struct Model {
  double c0 = 0.0;
  std::vector<ModelMode> modes;
};

int parameter_count(const Model& m) {
  int p = 1;
  for (const ModelMode& mode : m.modes) p += mode.oscillating ? 4 : 2;
  return p;
}

Eigen::VectorXd pack(const Model& m) {
  Eigen::VectorXd p(parameter_count(m));
  int i = 0;
  p(i++) = m.c0;
  for (const ModelMode& mode : m.modes) {
    p(i++) = mode.c;
    if (mode.oscillating) p(i++) = mode.d;
    p(i++) = mode.delta;
    if (mode.oscillating) p(i++) = mode.theta;
  }
  return p;
}

Model unpack(const Model& shape, const Eigen::VectorXd& p) {
  Model m = shape;
  int i = 0;
  m.c0 = p(i++);
  for (ModelMode& mode : m.modes) {
    mode.c = p(i++);
    if (mode.oscillating) mode.d = p(i++);
    mode.delta = p(i++);
    if (mode.oscillating) mode.theta = p(i++);
  }
  return m;
}

/// Model values and (optionally) the Jacobian with respect to pack() order.
void evaluate(const Model& m, const Eigen::VectorXd& tau, Eigen::VectorXd& values,
              Eigen::MatrixXd* jacobian) {
  const Eigen::Index N = tau.size();
  values.setConstant(N, m.c0);
  if (jacobian != nullptr) {
    jacobian->resize(N, parameter_count(m));
    jacobian->col(0).setOnes();
  }
  int col = 1;
  for (const ModelMode& mode : m.modes) {
    for (Eigen::Index n = 0; n < N; ++n) {
      const double t = tau(n);
      const double e = std::exp(-mode.delta * t);
      if (mode.oscillating) {
        const double cs = std::cos(mode.theta * t);
        const double sn = std::sin(mode.theta * t);
        const double v = e * (mode.c * cs + mode.d * sn);
        values(n) += v;
        if (jacobian != nullptr) {
          (*jacobian)(n, col) = e * cs;
          (*jacobian)(n, col + 1) = e * sn;
          (*jacobian)(n, col + 2) = -t * v;
          (*jacobian)(n, col + 3) = t * e * (mode.d * cs - mode.c * sn);
        }
      } else {
        const double v = mode.c * e;
        values(n) += v;
        if (jacobian != nullptr) {
          (*jacobian)(n, col) = e;
          (*jacobian)(n, col + 1) = -t * v;
        }
      }
    }
    col += mode.oscillating ? 4 : 2;
  }
}

/// Linear least squares for c0, c_k, d_k with the nonlinear parameters fixed.
void fit_linear(Model& m, const Eigen::VectorXd& tau, const Eigen::VectorXd& u) {
  const Eigen::Index N = tau.size();
  int P = 1;
  for (const ModelMode& mode : m.modes) P += mode.oscillating ? 2 : 1;
  Eigen::MatrixXd B(N, P);
  B.col(0).setOnes();
  int col = 1;
  for (const ModelMode& mode : m.modes) {
    for (Eigen::Index n = 0; n < N; ++n) {
      const double e = std::exp(-mode.delta * tau(n));
      B(n, col) = e * std::cos(mode.theta * tau(n));
      if (mode.oscillating) B(n, col + 1) = e * std::sin(mode.theta * tau(n));
    }
    col += mode.oscillating ? 2 : 1;
  }
  const Eigen::VectorXd x = B.colPivHouseholderQr().solve(u);
  m.c0 = x(0);
  col = 1;
  for (ModelMode& mode : m.modes) {
    mode.c = x(col);
    mode.d = mode.oscillating ? x(col + 1) : 0.0;
    col += mode.oscillating ? 2 : 1;
  }
}

double residual_ssr(const Model& m, const Eigen::VectorXd& tau, const Eigen::VectorXd& u) {
  Eigen::VectorXd values;
  evaluate(m, tau, values, nullptr);
  return (u - values).squaredNorm();
}

/// sum_n mode(n)^2: the energy of one mode over the record.
double mode_energy(const ModelMode& mode, const Eigen::VectorXd& tau) {
  double energy = 0.0;
  for (Eigen::Index n = 0; n < tau.size(); ++n) {
    const double t = tau(n);
    const double v = std::exp(-mode.delta * t) *
                     (mode.c * std::cos(mode.theta * t) + mode.d * std::sin(mode.theta * t));
    energy += v * v;
  }
  return energy;
}

/// Levenberg-Marquardt (Marquardt's diagonal scaling) on all parameters.
Model polish(const Model& start, const Eigen::VectorXd& tau, const Eigen::VectorXd& u,
             int iterations) {
  Model m = start;
  Eigen::VectorXd values;
  Eigen::MatrixXd J;
  Eigen::VectorXd p = pack(m);
  evaluate(m, tau, values, nullptr);
  double ssr = (u - values).squaredNorm();
  double lambda = 1e-3;
  for (int it = 0; it < iterations; ++it) {
    evaluate(m, tau, values, &J);
    const Eigen::VectorXd r = u - values;
    const Eigen::MatrixXd A = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r;
    bool improved = false;
    double ssr_new = ssr;
    while (lambda < 1e12) {
      Eigen::MatrixXd Ad = A;
      for (Eigen::Index i = 0; i < Ad.rows(); ++i) {
        Ad(i, i) += lambda * A(i, i) + std::numeric_limits<double>::min();
      }
      const Eigen::VectorXd dp = Ad.ldlt().solve(g);
      const Eigen::VectorXd p_new = p + dp;
      const Model trial = unpack(m, p_new);
      ssr_new = dp.allFinite() ? residual_ssr(trial, tau, u)
                               : std::numeric_limits<double>::infinity();
      if (std::isfinite(ssr_new) && ssr_new < ssr) {
        p = p_new;
        m = trial;
        lambda = std::max(lambda * 0.1, 1e-12);
        improved = true;
        break;
      }
      lambda *= 10.0;
    }
    if (!improved) break;
    const double decrease = ssr - ssr_new;
    ssr = ssr_new;
    if (decrease <= 1e-13 * ssr_new || ssr_new <= 1e-30 * static_cast<double>(u.size())) break;
  }
  for (ModelMode& mode : m.modes) {
    if (mode.oscillating && mode.theta < 0.0) {  // cos(-x) = cos x, sin(-x) = -sin x
      mode.theta = -mode.theta;
      mode.d = -mode.d;
    }
  }
  return m;
}

/// Drops insignificant modes (energy below significance x residual variance, or negligible
/// against the signal), keeps the max_modes most energetic. Returns true if any was dropped.
bool prune(Model& m, const Eigen::VectorXd& tau, const Eigen::VectorXd& u, int max_modes,
           double significance) {
  const double ssr = residual_ssr(m, tau, u);
  const double dof = std::max(1.0, static_cast<double>(u.size() - parameter_count(m)));
  const double variance = ssr / dof;
  const double total = u.squaredNorm();
  std::vector<std::pair<double, ModelMode>> ranked;
  for (const ModelMode& mode : m.modes) {
    const double e = mode_energy(mode, tau);
    if (e > significance * variance && e > 1e-20 * total && std::isfinite(e)) {
      ranked.emplace_back(e, mode);
    }
  }
  std::sort(ranked.begin(), ranked.end(),
            [](const auto& x, const auto& y) { return x.first > y.first; });
  if (static_cast<int>(ranked.size()) > max_modes) ranked.resize(static_cast<std::size_t>(max_modes));
  const bool dropped = ranked.size() != m.modes.size();
  m.modes.clear();
  for (const auto& entry : ranked) m.modes.push_back(entry.second);
  return dropped;
}

double wrap_phase(double phi) {
  phi = std::remainder(phi, 2.0 * kPi);  // in [-pi, pi]
  if (phi <= -kPi) phi += 2.0 * kPi;
  return phi;
}

struct Attempt {
  Model model;
  int order = 0;
  bool alias_suspected = false;
};

/// Pencil with stride D, conversion of the poles to real modes, linear fit, pruning, polishing.
Attempt run(const std::vector<double>& u, const Eigen::VectorXd& tau, const Eigen::VectorXd& uv,
            double tau_per_sample, int D, double peak_theta, const EstimatorOptions& options) {
  const int N = static_cast<int>(u.size());
  const double record = static_cast<double>(N - 1);  // record length in samples
  // Model order cap: each mode takes up to 2 poles, one for the offset, 2 spare for noise.
  const PencilResult pencil = matrix_pencil(u, D, 2 * options.max_modes + 3, options);
  Attempt attempt;
  attempt.order = pencil.order;
  for (const Complex& z : pencil.poles) {
    if (z.imag() < 0.0) continue;  // the conjugate partner of a pair already met
    const double radius = std::abs(z);
    if (!(radius > 1e-12)) continue;
    const double arg = std::arg(z);  // in [0, pi]
    const double theta = arg / D;                // rad per sample
    const double delta = -std::log(radius) / D;  // per sample
    if (delta > 2.0 || delta * record < -50.0) continue;  // unresolved transient / runaway
    if (D > 1 && arg > 0.5 * kPi) attempt.alias_suspected = true;
    ModelMode mode{};
    mode.delta = delta / tau_per_sample;
    if (z.imag() > 0.0 && theta * record >= 0.5 * kPi) {
      mode.oscillating = true;
      mode.theta = theta / tau_per_sample;
    } else {
      // Real pole (or an oscillation of less than a quarter period in the record).
      if (z.real() < 0.0 && z.imag() == 0.0 && D == 1) continue;  // Nyquist: noise
      if (std::abs(delta) * record < 0.1) continue;  // indistinguishable from the offset
      mode.oscillating = false;
      mode.theta = 0.0;
    }
    attempt.model.modes.push_back(mode);
  }
  // The strongest periodogram bin as a fallback candidate, unless a pencil pole lies within two
  // bins of it: the pencil (limited L) is a less sensitive detector than the periodogram for a
  // mode near the noise level; the significance test below decides whether it stays.
  if (peak_theta * record >= 0.5 * kPi) {
    const double resolution = 2.0 * 2.0 * kPi / N;  // two Fourier cells, rad per sample
    bool known = false;
    for (const ModelMode& mode : attempt.model.modes) {
      known = known || (mode.oscillating &&
                        std::abs(mode.theta * tau_per_sample - peak_theta) < resolution);
    }
    if (!known) attempt.model.modes.push_back({true, 0.0, 0.0, 0.0, peak_theta / tau_per_sample});
  }
  fit_linear(attempt.model, tau, uv);
  prune(attempt.model, tau, uv, options.max_modes, options.significance);
  fit_linear(attempt.model, tau, uv);
  for (int round = 0; round < 4; ++round) {
    if (options.polish_iterations > 0) {
      attempt.model = polish(attempt.model, tau, uv, options.polish_iterations);
    }
    if (!prune(attempt.model, tau, uv, options.max_modes, options.significance)) break;
    fit_linear(attempt.model, tau, uv);
  }
  return attempt;
}
}  // namespace

FrequencyEstimate estimate_modes(const std::vector<double>& time, const std::vector<double>& signal,
                                 int max_modes) {
  EstimatorOptions options;
  options.max_modes = max_modes;
  return estimate_modes(time, signal, options);
}

FrequencyEstimate estimate_modes(const std::vector<double>& time, const std::vector<double>& signal,
                                 const EstimatorOptions& options) {
  LBMLSM_CHECK(options.max_modes >= 1,
               "estimate_modes: max_modes = " << options.max_modes << " must be at least 1");
  LBMLSM_CHECK(time.size() == signal.size(), "estimate_modes: time has "
                                                 << time.size() << " samples but signal has "
                                                 << signal.size());
  const int N = static_cast<int>(signal.size());
  LBMLSM_CHECK(N >= std::max(16, options.minimum_samples),
               "estimate_modes: " << N << " samples are too few; need at least "
                                  << std::max(16, options.minimum_samples)
                                  << " (and at least " << options.minimum_periods
                                  << " periods of the dominant oscillation)");
  for (int n = 0; n < N; ++n) {
    LBMLSM_CHECK(std::isfinite(time[n]) && std::isfinite(signal[n]),
                 "estimate_modes: sample " << n << " (t = " << time[n] << ", y = " << signal[n]
                                           << ") is not finite");
  }
  const double t0 = time.front();
  const double dt = (time.back() - t0) / (N - 1);
  LBMLSM_CHECK(dt > 0.0, "estimate_modes: time must increase (t0 = " << t0 << ", t_end = "
                                                                     << time.back() << ")");
  const double tolerance = 1e-6 * dt + 4.0 * std::numeric_limits<double>::epsilon() *
                                           std::max(std::abs(t0), std::abs(time.back()));
  for (int n = 0; n < N; ++n) {
    const double expected = t0 + n * dt;
    LBMLSM_CHECK(std::abs(time[n] - expected) <= tolerance,
                 "estimate_modes: samples must be uniformly spaced; t[" << n << "] = " << time[n]
                     << " but uniform spacing dt = " << dt << " gives " << expected);
  }

  FrequencyEstimate estimate;
  estimate.samples = N;
  estimate.duration = (N - 1) * dt;
  estimate.start_time = t0;
  estimate.sampling_interval = dt;

  // Work on the centred, normalised signal u = (y - mean) / scale.
  double mean = 0.0;
  for (double y : signal) mean += y;
  mean /= N;
  double scale = 0.0;
  double variance = 0.0;
  for (double y : signal) {
    scale = std::max(scale, std::abs(y - mean));
    variance += (y - mean) * (y - mean);
  }
  estimate.signal_rms = std::sqrt(variance / N);
  estimate.offset = mean;
  if (!(scale > 0.0)) return estimate;  // a constant: no modes
  std::vector<double> u(static_cast<std::size_t>(N));
  Eigen::VectorXd uv(N);
  for (int n = 0; n < N; ++n) {
    u[n] = (signal[n] - mean) / scale;
    uv(n) = u[n];
  }
  const double tau_per_sample = 1.0 / (N - 1);
  Eigen::VectorXd tau(N);
  for (int n = 0; n < N; ++n) tau(n) = n * tau_per_sample;

  const SpectrumSummary spectrum = analyse_spectrum(u, N / 64);
  const int D = options.allow_lag_stride ? spectrum.lag_stride : 1;
  Attempt attempt = run(u, tau, uv, tau_per_sample, D, spectrum.peak_theta, options);
  estimate.lag_stride = D;
  if (attempt.alias_suspected) {
    // A pole above pi/2 per stride: the periodogram underestimated the band; redo unstrided.
    attempt = run(u, tau, uv, tau_per_sample, 1, spectrum.peak_theta, options);
    estimate.lag_stride = 1;
  }
  estimate.model_order = attempt.order;

  const Model& m = attempt.model;
  estimate.offset = mean + scale * m.c0;
  estimate.residual_rms = scale * std::sqrt(residual_ssr(m, tau, uv) / N);
  for (const ModelMode& mode : m.modes) {
    OscillationMode out{};
    out.angular_frequency = mode.oscillating ? mode.theta * tau_per_sample / dt : 0.0;
    out.damping_rate = mode.delta * tau_per_sample / dt;
    if (mode.oscillating) {
      out.amplitude = scale * std::hypot(mode.c, mode.d);
      out.phase = wrap_phase(std::atan2(-mode.d, mode.c));
    } else {
      out.amplitude = scale * std::abs(mode.c);
      out.phase = mode.c < 0.0 ? kPi : 0.0;
    }
    estimate.modes.push_back(out);
  }
  std::sort(estimate.modes.begin(), estimate.modes.end(),
            [](const OscillationMode& x, const OscillationMode& y) {
              return x.amplitude > y.amplitude;
            });

  if (std::any_of(estimate.modes.begin(), estimate.modes.end(),
                  [](const OscillationMode& m) { return m.angular_frequency > 0.0; })) {
    const OscillationMode& mode = dominant_mode(estimate);
    {
      const double periods = mode.angular_frequency * estimate.duration / (2.0 * kPi);
      LBMLSM_CHECK(periods >= options.minimum_periods,
                   "estimate_modes: the record (" << N << " samples over " << estimate.duration
                       << ") spans only " << periods
                       << " periods of its dominant oscillation (omega = "
                       << mode.angular_frequency << "); at least " << options.minimum_periods
                       << " are needed: record longer");
    }
  }
  return estimate;
}

double record_mean_square(const OscillationMode& mode, double duration) {
  // (1/T) int_0^T (A e^{-gamma t})^2 dt = A^2 (1 - e^{-2 gamma T}) / (2 gamma T), -> A^2 as
  // gamma T -> 0; expm1 keeps it exact for small |gamma T| and it is right for growing modes too.
  const double x = 2.0 * mode.damping_rate * duration;
  const double factor = std::abs(x) < 1e-12 ? 1.0 : -std::expm1(-x) / x;
  return mode.amplitude * mode.amplitude * factor;
}

const OscillationMode& dominant_mode(const FrequencyEstimate& estimate) {
  // By the mode's share of the record, not its amplitude at t0: a start-up transient can have
  // the largest amplitude and decay within a few steps (the rho_s/rho_f = 0.1 shell's
  // omega = 0.49 mode, damped at 0.21 per step, against its breathing mode at 0.017 per step).
  // A fitted "oscillation" of less than one period in the record is a slow trend (a drift of
  // the mean radius), which the mean square would favour: it is passed over when another
  // oscillating mode exists. If it is the only one it is returned, and estimate_modes refuses
  // the record as too short, as it does for any dominant mode of fewer than 3 periods.
  const OscillationMode* best = nullptr;
  for (const bool skip_trends : {true, false}) {
    double best_energy = -1.0;
    for (const OscillationMode& mode : estimate.modes) {
      if (!(mode.angular_frequency > 0.0)) continue;
      if (skip_trends && mode.angular_frequency * estimate.duration < 2.0 * kPi) continue;
      const double e = record_mean_square(mode, estimate.duration);
      if (best == nullptr || e > best_energy) {
        best = &mode;
        best_energy = e;
      }
    }
    if (best != nullptr) return *best;
  }
  LBMLSM_CHECK(false, "dominant_mode: the estimate has no oscillating mode ("
                          << estimate.modes.size() << " modes, all non-oscillating)");
  return estimate.modes.front();  // unreachable
}

double dominant_angular_frequency(const FrequencyEstimate& estimate) {
  return dominant_mode(estimate).angular_frequency;
}

double evaluate_model(const FrequencyEstimate& estimate, double t) {
  double y = estimate.offset;
  const double tau = t - estimate.start_time;
  for (const OscillationMode& mode : estimate.modes) {
    y += mode.amplitude * std::exp(-mode.damping_rate * tau) *
         std::cos(mode.angular_frequency * tau + mode.phase);
  }
  return y;
}

}  // namespace lbmlsm::analysis
