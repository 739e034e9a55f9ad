#pragma once
/// @file interface_acceleration.hpp
/// Acceleration of the fixed-point iteration of implicit coupling (docs/protocol.md,
/// "Sub-iterations"; the methods of preCICE's acceleration package). Within coupling step n the
/// coupler iterates on the interface forces: the solid computes the step from the input
/// F~_k, the fluid answers with the output F_k = H(F~_k), and the residual is r_k = F_k − F~_k.
/// An acceleration chooses the next input F~_{k+1} from the inputs and outputs seen so far; the
/// plain iteration F~_{k+1} = F_k is what the explicit scheme does once, and it diverges for a
/// light shell (the added-mass instability: |∂H/∂F~| ~ m_added/m_shell > 1).
///
/// The arrays are the 3n node-major forces of the protocol; every reduction runs in index
/// order, so the coupler's results do not depend on anything but the values.
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "lbmlsm/proto/scenario.pb.h"

namespace lbmlsm::acceleration {

/// |output − input|₂ / |output|₂, summed in index order: the relative residual of one
/// iteration. 0 when both are zero; +inf when only the output is.
double relative_residual(const double* input, const double* output, std::size_t n);

class InterfaceAcceleration {
 public:
  virtual ~InterfaceAcceleration();

  /// The next input of the step in progress, from iteration k's input F~_k and output
  /// H(F~_k) (n values each; iteration counts from 0 at each step's start) into `next`
  /// (n values, may alias neither).
  virtual void next_input(int iteration, const double* input, const double* output, double* next,
                          std::size_t n) = 0;
  /// The step ends after iteration `iteration` (converged or not) with that input and output:
  /// keeps what later steps reuse (IQN-ILS: this step's columns, the last one included), drops
  /// the rest.
  virtual void end_step(int iteration, const double* input, const double* output, std::size_t n) = 0;
  /// What later steps depend on (Aitken's factor, IQN-ILS's reused columns), as doubles for
  /// the coupler's checkpoint; restore_state() puts it back in a fresh object of the same
  /// settings, so a restarted run continues bit for bit.
  virtual std::vector<double> saved_state() const = 0;
  virtual void restore_state(const std::vector<double>& state) = 0;
  /// "AITKEN" or "IQN_ILS".
  virtual std::string name() const = 0;
};

/// The acceleration the scene's coupling.implicit asks for.
std::unique_ptr<InterfaceAcceleration> make_acceleration(const proto::ImplicitCoupling& settings);

}  // namespace lbmlsm::acceleration
