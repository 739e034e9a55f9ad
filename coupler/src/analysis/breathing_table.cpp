/// @file breathing_table.cpp
/// breathing_table: prints the analytic curves of Fig. 6 (Buxton et al. 2005) as CSV:
/// omega R / c_f against c_s / c_f for the shell in vacuo (B23), filled (B27), the rigid
/// cavity (B30), Lamb's thin shell (B25) and the thin filled shell (B29).
#include <cstdlib>
#include <iostream>
#include <string>

#include "lbmlsm/analysis/frequency_table.hpp"
#include "lbmlsm/common/check.hpp"

namespace {
void print_help(const char* program) {
  const lbmlsm::analysis::BreathingTableOptions d;
  std::cout
      << "Usage: " << program << " [options]\n"
      << "Prints the analytic breathing-mode frequencies omega R / c_f against c_s / c_f\n"
      << "(Fig. 6 of Buxton et al., PRE 71, 056707 (2005)) as CSV on standard output.\n"
      << "c_f is fixed; c_s is varied through the Young's modulus (Eq. B3).\n\n"
      << "Options (lattice units; defaults in brackets):\n"
      << "  --R VALUE          middle radius of the shell [" << d.middle_radius << "]\n"
      << "  --h VALUE          shell thickness [" << d.thickness << "]\n"
      << "  --rho-s VALUE      shell density [" << d.shell_density << "]\n"
      << "  --rho-f VALUE      fluid density [" << d.fluid_density << "]\n"
      << "  --cf VALUE         fluid sound speed [1/sqrt(3)]\n"
      << "  --nu VALUE         Poisson ratio [" << d.poisson_ratio << "]\n"
      << "  --ratio-min VALUE  first c_s/c_f [" << d.ratio_min << "]\n"
      << "  --ratio-max VALUE  last c_s/c_f [" << d.ratio_max << "]\n"
      << "  --points N         number of c_s/c_f values [" << d.points << "]\n"
      << "  --branches N       branches per family [" << d.branches << "]\n"
      << "  --help             this text\n\n"
      << "Columns: cs_over_cf, young_modulus, lamb (B25), vacuo_k (B23), filled_k (B27),\n"
      << "rigid_cavity_k (B30, radius b = R - h/2), thin_shell_filled_1 (B29).\n";
}

double parse_double(const std::string& option, const char* text) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  LBMLSM_CHECK(end != text && *end == '\0', "option " << option << ": '" << text
                                                      << "' is not a number");
  return v;
}

int parse_int(const std::string& option, const char* text) {
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  LBMLSM_CHECK(end != text && *end == '\0', "option " << option << ": '" << text
                                                      << "' is not an integer");
  return static_cast<int>(v);
}
}  // namespace

int main(int argc, char** argv) {
  try {
    lbmlsm::analysis::BreathingTableOptions options;
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      if (arg == "--help" || arg == "-h") {
        print_help(argv[0]);
        return 0;
      }
      LBMLSM_CHECK(i + 1 < argc, "option " << arg << " needs a value (see --help)");
      const char* value = argv[++i];
      if (arg == "--R") {
        options.middle_radius = parse_double(arg, value);
      } else if (arg == "--h") {
        options.thickness = parse_double(arg, value);
      } else if (arg == "--rho-s") {
        options.shell_density = parse_double(arg, value);
      } else if (arg == "--rho-f") {
        options.fluid_density = parse_double(arg, value);
      } else if (arg == "--cf") {
        options.fluid_sound_speed = parse_double(arg, value);
      } else if (arg == "--nu") {
        options.poisson_ratio = parse_double(arg, value);
      } else if (arg == "--ratio-min") {
        options.ratio_min = parse_double(arg, value);
      } else if (arg == "--ratio-max") {
        options.ratio_max = parse_double(arg, value);
      } else if (arg == "--points") {
        options.points = parse_int(arg, value);
      } else if (arg == "--branches") {
        options.branches = parse_int(arg, value);
      } else {
        LBMLSM_CHECK(false, "unknown option " << arg << " (see --help)");
      }
    }
    lbmlsm::analysis::write_breathing_table_csv(
        std::cout, lbmlsm::analysis::breathing_frequency_table(options));
    return 0;
  } catch (const lbmlsm::Error& e) {
    std::cerr << "breathing_table: " << e.what() << '\n';
    return 1;
  }
}
