#pragma once
/// @file frequency_estimator.hpp
/// Estimation of damped oscillation modes from a uniformly sampled record, e.g. the mean
/// radial displacement of the shell in the breathing-mode runs of Sec. III A (Figs. 3, 5, 6):
///
///   y(t) ~ offset + sum_k A_k exp(-gamma_k (t - t0)) cos(omega_k (t - t0) + phi_k),
///
/// with t0 = time.front() (the first sample; amplitudes and phases refer to it).
///
/// Method: (1) a Hann-windowed periodogram decides the highest frequency present and hence a
/// lag stride D such that every significant spectral peak stays below pi/4 per stride (so no
/// mode visible in the data can alias; D = 1 when nothing rises above the noise floor);
/// (2) the matrix pencil / shift-invariance method (Hua & Sarkar 1990) on the Hankel matrix
/// H(n, j) = y[n + j D] with L + 1 <= 161 columns and all N - L D rows: its right singular
/// vectors (from the (L+1)^2 Gram matrix) give the signal subspace, whose dimension (the model
/// order, at most 2 max_modes + 3) is the number of singular values above max(1e-6 s_1, 3 x the
/// median of the noise tail); the poles z_k of the shift-invariance equation give
/// omega_k = |arg z_k| / (D dt), gamma_k = -ln|z_k| / (D dt); conjugate pairs merge into one
/// real mode, the z = 1 pole into the offset; the strongest periodogram peak is added as a
/// candidate if no pole is near it (the periodogram is the more sensitive detector near the
/// noise level); (3) amplitudes and phases by linear least squares on all N samples; (4) modes
/// whose energy sum_n mode(n)^2 is below 50 x the residual variance are dropped (white noise
/// alone gives no mode), at most max_modes are kept (largest energy), and the full nonlinear
/// model is polished by Levenberg-Marquardt on all samples. If a pole with D > 1 lies above
/// pi/2 per stride (possible aliasing), the estimate is redone with D = 1.
/// Cost O(N L) + O(L^3): ~40 ms for N = 20000 (measured, two modes plus noise).
#include <vector>

namespace lbmlsm::analysis {

/// One damped oscillation A exp(-gamma (t - t0)) cos(omega (t - t0) + phi). A non-oscillating
/// exponential (real pole) has angular_frequency = 0 and phase 0 or pi; amplitude >= 0 always.
struct OscillationMode {
  double angular_frequency;  ///< omega >= 0, rad per unit of `time`
  double damping_rate;       ///< gamma, per unit of `time` (negative: growing)
  double amplitude;          ///< A >= 0 at t = t0 (time.front())
  double phase;              ///< phi in (-pi, pi] at t = t0
};

/// Result of estimate_modes().
struct FrequencyEstimate {
  std::vector<OscillationMode> modes;  ///< sorted by amplitude, largest first
  double offset = 0.0;                 ///< the constant (z = 1) term
  double residual_rms = 0.0;           ///< rms of signal - model over all samples
  double signal_rms = 0.0;             ///< rms of signal - mean(signal)
  int samples = 0;                     ///< N
  double duration = 0.0;               ///< (N - 1) dt
  double start_time = 0.0;             ///< t0 = time.front(), origin of amplitudes and phases
  double sampling_interval = 0.0;      ///< dt
  int lag_stride = 1;                  ///< D chosen from the periodogram (1: no decimation)
  int model_order = 0;                 ///< number of poles kept by the matrix pencil
};

/// Tuning of estimate_modes(); the defaults are what the two-argument overload uses.
struct EstimatorOptions {
  int max_modes = 4;                ///< at most this many modes are returned
  double minimum_periods = 3.0;     ///< refuse if the dominant mode spans fewer periods
  int minimum_samples = 16;         ///< refuse shorter records
  int max_pencil_columns = 160;     ///< cap on the pencil parameter L
  double singular_value_tolerance = 1e-6;  ///< relative floor on singular values (model order)
  double noise_factor = 3.0;        ///< singular values must exceed this x the noise-tail median
  double significance = 50.0;       ///< keep a mode if sum_n mode(n)^2 > this x residual variance
  int polish_iterations = 60;       ///< Levenberg-Marquardt iterations (0: no polishing)
  bool allow_lag_stride = true;     ///< allow D > 1 (decided from the periodogram)
};

/// Estimates the damped oscillation modes of a uniformly sampled signal (see the file comment).
/// Throws lbmlsm::Error (LBMLSM_CHECK) if the sizes differ, N < 16, a value is not finite, the
/// sampling is not uniform (to 1e-6 dt), or the dominant oscillating mode (dominant_mode())
/// spans fewer than 3 periods of the record. A constant signal gives no modes.
FrequencyEstimate estimate_modes(const std::vector<double>& time, const std::vector<double>& signal,
                                 int max_modes = 4);

/// As above with explicit options.
FrequencyEstimate estimate_modes(const std::vector<double>& time, const std::vector<double>& signal,
                                 const EstimatorOptions& options);

/// The mean square of a mode's envelope over the record, (1/T) int_0^T (A e^{-gamma t})^2 dt
/// with T = duration: A^2 for an undamped mode, less for one that decays within the record.
double record_mean_square(const OscillationMode& mode, double duration);

/// The oscillating mode (angular_frequency > 0) of largest record_mean_square(), i.e. the one
/// that carries most of the signal; with equal damping that is the largest amplitude.
/// Zero-frequency modes and the offset are ignored, and so are oscillations of less than one
/// period in the record (slow trends) unless no other mode oscillates. Throws lbmlsm::Error if
/// no mode oscillates.
const OscillationMode& dominant_mode(const FrequencyEstimate& estimate);

/// dominant_mode(estimate).angular_frequency.
double dominant_angular_frequency(const FrequencyEstimate& estimate);

/// The fitted model evaluated at time t.
double evaluate_model(const FrequencyEstimate& estimate, double t);

}  // namespace lbmlsm::analysis
