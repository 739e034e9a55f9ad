#pragma once
/// @file check.hpp
/// The two error paths of lbmlsm (after preCICE):
///  - LBMLSM_CHECK(cond, message-stream): a user-facing error. Always compiled in; throws
///    lbmlsm::Error with a formatted message. Use it for bad input, bad physics, dead peers.
///  - LBMLSM_ASSERT(cond): an internal invariant. Compiled out when NDEBUG is defined (Release).
#include <sstream>
#include <stdexcept>
#include <string>

namespace lbmlsm {

/// A user-facing error: the message says what is wrong and, where possible, what to do.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

namespace detail {
[[noreturn]] void assertion_failed(const char* expression, const char* file, int line);
}  // namespace detail

}  // namespace lbmlsm

/// Throws lbmlsm::Error(message) unless cond holds; message is an ostream expression:
///   LBMLSM_CHECK(tau > 0.5, "relaxation time tau = " << tau << " must exceed 1/2");
#define LBMLSM_CHECK(cond, message)                   \
  do {                                                \
    if (!(cond)) {                                    \
      std::ostringstream lbmlsm_check_stream_;        \
      lbmlsm_check_stream_ << message;                \
      throw ::lbmlsm::Error(lbmlsm_check_stream_.str()); \
    }                                                 \
  } while (false)

#ifdef NDEBUG
#define LBMLSM_ASSERT(cond) ((void)0)
#else
#define LBMLSM_ASSERT(cond) \
  ((cond) ? (void)0 : ::lbmlsm::detail::assertion_failed(#cond, __FILE__, __LINE__))
#endif
