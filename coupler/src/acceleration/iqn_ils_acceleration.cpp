#include "lbmlsm/acceleration/iqn_ils_acceleration.hpp"

#include <cmath>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::acceleration {

namespace {

double dot(const double* a, const double* b, std::size_t n) {
  double sum = 0;  // index order: deterministic
  for (std::size_t i = 0; i < n; ++i) sum += a[i] * b[i];
  return sum;
}

}  // namespace

IqnIlsAcceleration::IqnIlsAcceleration(double initial_relaxation, int reuse)
    : initial_relaxation_(initial_relaxation), reuse_(reuse) {
  LBMLSM_CHECK(initial_relaxation > 0 && initial_relaxation <= 1,
               "IQN-ILS acceleration: initial relaxation " << initial_relaxation << " outside (0, 1]");
  LBMLSM_CHECK(reuse >= 0, "IQN-ILS acceleration: reuse " << reuse << " < 0");
}

void IqnIlsAcceleration::next_input(int iteration, const double* input, const double* output, double* next,
                                    std::size_t n) {
  std::vector<double> residual;
  add_column(iteration, input, output, n, residual);

  // The columns, newest first: this step's, then the reused steps'. No more than n can be
  // independent.
  std::vector<const Column*> columns;
  for (const Column& c : current_) columns.push_back(&c);
  for (const auto& step : past_)
    for (const Column& c : step) columns.push_back(&c);
  if (columns.size() > n) columns.resize(n);

  // QR of V by modified Gram–Schmidt, dropping nearly dependent columns (kFilterLimit).
  std::vector<std::vector<double>> q;   // orthonormal columns
  std::vector<std::vector<double>> r;   // r[j][i]: R(i, j), i ≤ j
  std::vector<const Column*> kept;
  for (const Column* c : columns) {
    std::vector<double> u = c->v;
    const double norm = std::sqrt(dot(u.data(), u.data(), n));
    if (norm == 0) continue;
    std::vector<double> rj(q.size() + 1, 0.0);
    for (std::size_t i = 0; i < q.size(); ++i) {
      rj[i] = dot(q[i].data(), u.data(), n);
      for (std::size_t k = 0; k < n; ++k) u[k] -= rj[i] * q[i][k];
    }
    const double orthogonal = std::sqrt(dot(u.data(), u.data(), n));
    if (orthogonal < kFilterLimit * norm) continue;
    rj[q.size()] = orthogonal;
    for (double& x : u) x /= orthogonal;
    q.push_back(std::move(u));
    r.push_back(std::move(rj));
    kept.push_back(c);
  }
  columns_used_ = kept.size();
  if (kept.empty()) {
    // No model of the inverse Jacobian yet: constant under-relaxation.
    for (std::size_t i = 0; i < n; ++i) next[i] = input[i] + initial_relaxation_ * residual[i];
    return;
  }
  // α = argmin |V α + r|: R α = −Qᵀ r, back substitution.
  const std::size_t m = kept.size();
  std::vector<double> alpha(m);
  for (std::size_t i = 0; i < m; ++i) alpha[i] = -dot(q[i].data(), residual.data(), n);
  for (std::size_t j = m; j-- > 0;) {
    for (std::size_t k = j + 1; k < m; ++k) alpha[j] -= r[k][j] * alpha[k];
    alpha[j] /= r[j][j];
  }
  for (std::size_t i = 0; i < n; ++i) next[i] = output[i];
  for (std::size_t j = 0; j < m; ++j)
    for (std::size_t i = 0; i < n; ++i) next[i] += alpha[j] * kept[j]->w[i];
}

void IqnIlsAcceleration::add_column(int iteration, const double* input, const double* output, std::size_t n,
                                    std::vector<double>& residual) {
  residual.resize(n);
  for (std::size_t i = 0; i < n; ++i) residual[i] = output[i] - input[i];
  if (iteration > 0) {
    LBMLSM_ASSERT(last_output_.size() == n);
    Column c{std::vector<double>(n), std::vector<double>(n)};
    for (std::size_t i = 0; i < n; ++i) {
      c.v[i] = residual[i] - last_residual_[i];
      c.w[i] = output[i] - last_output_[i];
    }
    current_.push_front(std::move(c));
  }
  last_output_.assign(output, output + n);
  last_residual_ = residual;
}

void IqnIlsAcceleration::end_step(int iteration, const double* input, const double* output, std::size_t n) {
  // The last iteration's column belongs to this step's model too (preCICE adds it on
  // convergence); it matters only when the columns are reused.
  if (reuse_ > 0) {
    std::vector<double> residual;
    add_column(iteration, input, output, n, residual);
  }
  if (reuse_ > 0 && !current_.empty()) past_.push_front(std::move(current_));
  while (past_.size() > static_cast<std::size_t>(reuse_)) past_.pop_back();
  current_.clear();
  last_output_.clear();
  last_residual_.clear();
}

std::vector<double> IqnIlsAcceleration::saved_state() const {
  // [steps, then per step: columns, length, then per column v and w]; between steps only the
  // reused columns are state.
  std::vector<double> state{static_cast<double>(past_.size())};
  for (const auto& step : past_) {
    state.push_back(static_cast<double>(step.size()));
    state.push_back(step.empty() ? 0.0 : static_cast<double>(step.front().v.size()));
    for (const Column& c : step) {
      state.insert(state.end(), c.v.begin(), c.v.end());
      state.insert(state.end(), c.w.begin(), c.w.end());
    }
  }
  return state;
}

void IqnIlsAcceleration::restore_state(const std::vector<double>& state) {
  const char* what = "IQN-ILS acceleration: a malformed saved state";
  LBMLSM_CHECK(!state.empty(), what);
  past_.clear();
  std::size_t at = 0;
  const auto steps = static_cast<std::size_t>(state[at++]);
  for (std::size_t s = 0; s < steps; ++s) {
    LBMLSM_CHECK(at + 2 <= state.size(), what);
    const auto count = static_cast<std::size_t>(state[at++]);
    const auto n = static_cast<std::size_t>(state[at++]);
    LBMLSM_CHECK(at + count * 2 * n <= state.size(), what);
    std::deque<Column> step;
    for (std::size_t c = 0; c < count; ++c) {
      Column column{{state.begin() + static_cast<long>(at), state.begin() + static_cast<long>(at + n)},
                    {state.begin() + static_cast<long>(at + n), state.begin() + static_cast<long>(at + 2 * n)}};
      at += 2 * n;
      step.push_back(std::move(column));
    }
    past_.push_back(std::move(step));
  }
  LBMLSM_CHECK(at == state.size(), what);
}

}  // namespace lbmlsm::acceleration
