#include "lbmlsm/common/command_line.hpp"

#include <sstream>

// Like LBMLSM_CHECK, but throws UsageError.
#define LBMLSM_USAGE_CHECK(condition, message) \
  do {                                         \
    if (!(condition)) {                        \
      std::ostringstream usage_message_;       \
      usage_message_ << message;               \
      throw ::lbmlsm::UsageError(usage_message_.str()); \
    }                                          \
  } while (false)

#include <cstdio>
#include <sstream>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm {

CommandLine::CommandLine(std::string program, std::string summary)
    : program_(std::move(program)), summary_(std::move(summary)) {}

void CommandLine::add_option(const std::string& name, const std::string& value_name,
                             const std::string& help, std::optional<std::string> default_value,
                             bool repeatable) {
  options_.push_back({name, value_name, help, std::move(default_value), repeatable, true});
}

void CommandLine::add_flag(const std::string& name, const std::string& help) {
  options_.push_back({name, "", help, std::nullopt, false, false});
}

const CommandLine::Option* CommandLine::find(const std::string& name) const {
  for (const auto& o : options_)
    if (o.name == name) return &o;
  return nullptr;
}

bool CommandLine::parse(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::fputs(help().c_str(), stdout);
      return false;
    }
    LBMLSM_USAGE_CHECK(arg.rfind("--", 0) == 0,
                 program_ << ": unexpected argument '" << arg << "' (see " << program_ << " --help)");
    std::string name = arg.substr(2), value;
    bool has_value = false;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_value = true;
    }
    const Option* option = find(name);
    LBMLSM_USAGE_CHECK(option != nullptr,
                 program_ << ": unknown option --" << name << " (see " << program_ << " --help)");
    if (option->takes_value && !has_value) {
      LBMLSM_USAGE_CHECK(i + 1 < argc, program_ << ": option --" << name << " needs a value ("
                                          << option->value_name << ")");
      value = argv[++i];
    }
    LBMLSM_USAGE_CHECK(option->takes_value || !has_value,
                 program_ << ": option --" << name << " takes no value");
    auto& stored = values_[name];
    LBMLSM_USAGE_CHECK(option->repeatable || stored.empty(),
                 program_ << ": option --" << name << " given more than once");
    stored.push_back(value);
  }
  return true;
}

bool CommandLine::has(const std::string& name) const {
  auto it = values_.find(name);
  return it != values_.end() && !it->second.empty();
}

std::string CommandLine::get(const std::string& name) const {
  if (has(name)) return values_.at(name).back();
  const Option* option = find(name);
  LBMLSM_ASSERT(option != nullptr);
  LBMLSM_USAGE_CHECK(option->default_value.has_value(),
               program_ << ": option --" << name << " " << option->value_name << " is required");
  return *option->default_value;
}

std::vector<std::string> CommandLine::get_all(const std::string& name) const {
  return has(name) ? values_.at(name) : std::vector<std::string>{};
}

double CommandLine::get_double(const std::string& name) const {
  const std::string text = get(name);
  try {
    std::size_t used = 0;
    double v = std::stod(text, &used);
    if (used == text.size()) return v;
  } catch (...) {
  }
  LBMLSM_USAGE_CHECK(false, program_ << ": option --" << name << " expects a number, got '" << text << "'");
}

long long CommandLine::get_int(const std::string& name) const {
  const std::string text = get(name);
  try {
    std::size_t used = 0;
    long long v = std::stoll(text, &used);
    if (used == text.size()) return v;
  } catch (...) {
  }
  LBMLSM_USAGE_CHECK(false, program_ << ": option --" << name << " expects an integer, got '" << text << "'");
}

std::string CommandLine::help() const {
  std::ostringstream s;
  s << "usage: " << program_ << " [options]\n\n" << summary_ << "\n\noptions:\n";
  for (const auto& o : options_) {
    std::string head = "  --" + o.name + (o.takes_value ? " " + o.value_name : "");
    s << head;
    if (head.size() < 28) s << std::string(28 - head.size(), ' ');
    else s << "\n" << std::string(28, ' ');
    s << o.help;
    if (o.default_value && !o.default_value->empty()) s << " (default: " << *o.default_value << ")";
    if (o.repeatable) s << " (repeatable)";
    s << "\n";
  }
  s << "  --help                    print this help and exit\n";
  return s.str();
}

}  // namespace lbmlsm
