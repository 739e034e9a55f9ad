#pragma once
/// @file command_line.hpp
/// A small GNU-style option parser shared by every lbmlsm executable: `--name VALUE`,
/// `--name=VALUE`, repeatable options, flags, and a generated `--help` text.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm {

/// A bad command line (unknown option, missing or malformed value): the executables exit with
/// kExitUsage (2) for it, not with the run-failure code.
class UsageError : public Error {
 public:
  using Error::Error;
};

/// Throws UsageError(message) unless `condition` (for the executables' own option checks).
inline void require_usage(bool condition, const std::string& message) {
  if (!condition) throw UsageError(message);
}

class CommandLine {
 public:
  /// `program` and `summary` head the --help text.
  CommandLine(std::string program, std::string summary);

  /// An option that takes a value; `value_name` appears in --help ("--scene FILE").
  void add_option(const std::string& name, const std::string& value_name, const std::string& help,
                  std::optional<std::string> default_value = std::nullopt, bool repeatable = false);
  /// An option without a value.
  void add_flag(const std::string& name, const std::string& help);

  /// Parses argv. Returns false when --help was given (the help text has been printed).
  /// Throws lbmlsm::Error on unknown options or missing values, naming the option.
  bool parse(int argc, char** argv);

  bool has(const std::string& name) const;
  std::string get(const std::string& name) const;   // throws if absent and no default
  std::vector<std::string> get_all(const std::string& name) const;
  double get_double(const std::string& name) const;
  long long get_int(const std::string& name) const;
  bool flag(const std::string& name) const { return has(name); }

  std::string help() const;

 private:
  struct Option {
    std::string name, value_name, help;
    std::optional<std::string> default_value;
    bool repeatable = false;
    bool takes_value = true;
  };
  std::string program_, summary_;
  std::vector<Option> options_;
  std::map<std::string, std::vector<std::string>> values_;
  const Option* find(const std::string& name) const;
};

}  // namespace lbmlsm
