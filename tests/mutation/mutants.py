"""The mutants of the mutation check (issue 13): small source patches, each a 1 % error in one
coefficient of the model (or an off-by-one where the quantity is an integer), applied one at a
time to a copy of the tree by run_mutants.py.

A mutant is a dict:
  id           short name, used by --only
  description  the model coefficient, the paper equation and what the patch does
  edits        list of {file, snippet, replacement}: `snippet` must occur EXACTLY ONCE in `file`
               (path relative to the repository root); run_mutants.py refuses to run otherwise,
               so that a refactoring cannot silently turn a mutant into a no-op. Most mutants have
               one edit; a coefficient that is written out in two places (the two AA-pattern
               half steps of the fast kernel) gets one edit per place, so that the mutant is a
               consistent bug rather than a half-applied one.

To add a mutant: copy an entry, make the snippet long enough to be unique (a multi-line snippet
with its comment is fine), and check it with
  /usr/bin/python3 tests/mutation/run_mutants.py --check
which only verifies that every snippet occurs exactly once in the working tree.
"""

SPRING = "solid_solver/src/spring_network.cpp"
SOLVER = "solid_solver/src/lattice_spring_solver.cpp"
SWEEP = "solid_solver/src/spring_network_sweep.cpp"  # fused velocity Verlet (issue 9)
SOLID_APP = "solid_solver/app/solid_process.cpp"
STABILITY = "solid_solver/src/time_step_stability.cpp"
D3Q19 = "fluid_solver/include/lbmlsm/fluid/d3q19.hpp"
RELAX = "fluid_solver/src/relaxation.cpp"
FAST = "fluid_solver/src/fast_fluid_lattice.cpp"
COLLISION = "fluid_solver/src/collision.cpp"
COUPLING = "fluid_solver/src/shell_coupling.cpp"
LATTICE = "fluid_solver/src/fluid_lattice.cpp"
MODES = "coupler/src/analysis/breathing_modes.cpp"
EQUATIONS = "coupler/src/analysis/breathing_mode_equations.cpp"
REPORT = "coupler/app/breathing_report.cpp"
WALL_H = "solid_solver/include/lbmlsm/solid/wall_force.hpp"  # walls, Eqs. 18-19 (issue 10)
WALL = "solid_solver/src/wall_force.cpp"


def edit(file, snippet, replacement):
    return {"file": file, "snippet": snippet, "replacement": replacement}


# d^-2.02 for the GCC vector type V4 of shell_coupling.cpp: pow per lane (padding lanes hold
# +inf, pow(inf, 1.01) = inf, 1/inf = 0 as before; they are masked anyway).
_POW_V4 = "[](V4 v) { for (int l = 0; l < 4; ++l) v[l] = std::pow(v[l], 1.01); return v; }(d2)"

# The relaxation factors of the two AA half steps of the fast kernel (same line, told apart by
# the line before it).
_OMEGA_LINE = ("const double omega = 1.0 + relaxation_.lambda, "
               "omega_bulk = 1.0 + relaxation_.lambda_bulk;")
_EVEN_OMEGA = "stride_];\n  }\n  " + _OMEGA_LINE
_ODD_OMEGA = "(streaming, Eq. 1).\n  " + _OMEGA_LINE

MUTANTS = [
    # ---- solid: lattice spring model (Sec. II B, Eqs. 8-11) ----------------------------------
    {
        "id": "k_from_E",
        "description": "spring constant k = 2E/5 (E = 5k/2, Sec. II B) 1 % high: 0.4 E -> 0.404 E",
        "edits": [edit(SPRING, "spring_constant_(0.4 * young_modulus),",
                       "spring_constant_(0.404 * young_modulus),")],
    },
    {
        "id": "node_mass",
        "description": "node mass M = rho_s dx^3 (Sec. II B) 1 % high",
        "edits": [edit(SPRING, "node_mass_(density),", "node_mass_(1.01 * density),")],
    },
    {
        "id": "k110_force",
        "description": "{110} springs 1 % stiffer than {100} in the force kernel only (Eq. 9; "
                       "E = 5k/2 and nu = 1/4 need equal k for both families)",
        "edits": [edit(SPRING, "const double c = k * (1.0 - r0 / std::sqrt(r2));",
                       "const double c = (s >= 6 ? 1.01 * k : k) * (1.0 - r0 / std::sqrt(r2));")],
    },
    {
        "id": "verlet_half_kick",
        "description": "velocity Verlet half kick v += a dt/2 (Eq. 11) 1 % high: 0.5 dt -> 0.505 dt "
                       "(in the fused leapfrog form: the first and last half kicks of a coupling step)",
        "edits": [edit(SWEEP, "const double half_dt = 0.5 * dt;",
                       "const double half_dt = 0.505 * dt;")],
    },
    {
        "id": "lsm_dt",
        "description": "LSM substep dt = coupling step / substeps 1 % long: the shell's clock runs "
                       "1 % fast against the fluid's",
        "edits": [edit(SOLVER, "time_step_(coupling_time_step / substeps)",
                       "time_step_(1.01 * coupling_time_step / substeps)")],
    },
    {
        "id": "lsm_one_fewer_substep",
        "description": "the Verlet loop runs one substep fewer than chosen (off by one; dt stays "
                       "coupling step / substeps, so the shell lags the fluid)",
        "edits": [edit(SOLVER, "external_forces_, time_step_, substeps_);",
                       "external_forces_, time_step_, substeps_ - 1);")],
    },
    {
        "id": "substeps_chosen_one_fewer",
        "description": "choose_substeps() returns one substep fewer than the smallest n with "
                       "omega_max dt <= 1.5 (automatic substep count; dt stays consistent)",
        "edits": [edit(STABILITY,
                       "return smallest_substeps(omega_max * coupling_time_step, target_omega_dt, false);",
                       "return std::max(1, smallest_substeps(omega_max * coupling_time_step, "
                       "target_omega_dt, false) - 1);")],
    },
    {
        "id": "verlet_limit_loose",
        "description": "stability bound omega_max dt < 2 of velocity Verlet 1 % looser (2.02): "
                       "an unstable requested substep count would be accepted",
        "edits": [edit(STABILITY, "constexpr double kVerletLimit = 2.0;",
                       "constexpr double kVerletLimit = 2.02;")],
    },
    # ---- fluid: D3Q19 LBM (Sec. II A, Eqs. 1-7) ---------------------------------------------
    {
        "id": "lambda_from_eta",
        "description": "shear eigenvalue from eta (Eq. 7 inverted): realised eta 1 % high",
        "edits": [edit(RELAX, "r.lambda = -1.0 / (shear_viscosity / (density * cs2) + 0.5);",
                       "r.lambda = -1.0 / (1.01 * shear_viscosity / (density * cs2) + 0.5);")],
    },
    {
        "id": "lambdaB_from_etaB",
        "description": "bulk eigenvalue from eta_B (Eq. 7 inverted): realised eta_B 1 % high",
        "edits": [edit(RELAX,
                       "r.lambda_bulk = -2.0 / (3.0 * bulk_viscosity / (density * cs2) + 1.0);",
                       "r.lambda_bulk = -2.0 / (3.03 * bulk_viscosity / (density * cs2) + 1.0);")],
    },
    {
        "id": "lambda_fast_kernel",
        "description": "shear eigenvalue lambda as the fast kernel applies it (Eq. 5, 1 + lambda "
                       "on the deviatoric stress) 1 % high in magnitude, both half steps (Eq. 7's "
                       "formula itself untouched: a flow test must see it)",
        "edits": [edit(FAST, _EVEN_OMEGA, _EVEN_OMEGA.replace(
                           "1.0 + relaxation_.lambda,", "1.0 + 1.01 * relaxation_.lambda,")),
                  edit(FAST, _ODD_OMEGA, _ODD_OMEGA.replace(
                           "1.0 + relaxation_.lambda,", "1.0 + 1.01 * relaxation_.lambda,"))],
    },
    {
        "id": "lambdaB_fast_kernel",
        "description": "bulk eigenvalue lambda_B as the fast kernel applies it (Eq. 5, 1 + "
                       "lambda_B on the trace) 1 % high in magnitude, both half steps",
        "edits": [edit(FAST, _EVEN_OMEGA, _EVEN_OMEGA.replace(
                           "1.0 + relaxation_.lambda_bulk;", "1.0 + 1.01 * relaxation_.lambda_bulk;")),
                  edit(FAST, _ODD_OMEGA, _ODD_OMEGA.replace(
                           "1.0 + relaxation_.lambda_bulk;", "1.0 + 1.01 * relaxation_.lambda_bulk;"))],
    },
    {
        "id": "lambda_both_kernels",
        "description": "lambda_fast_kernel and the same error in the reference kernel "
                       "(collision.cpp): a misread of Eq. 5 that both kernels share, so that only "
                       "a flow test against theory can see it",
        "edits": [edit(FAST, _EVEN_OMEGA, _EVEN_OMEGA.replace(
                           "1.0 + relaxation_.lambda,", "1.0 + 1.01 * relaxation_.lambda,")),
                  edit(FAST, _ODD_OMEGA, _ODD_OMEGA.replace(
                           "1.0 + relaxation_.lambda,", "1.0 + 1.01 * relaxation_.lambda,")),
                  edit(COLLISION, "(1.0 + relaxation.lambda) * deviatoric",
                       "(1.0 + 1.01 * relaxation.lambda) * deviatoric")],
    },
    {
        "id": "lambdaB_both_kernels",
        "description": "lambdaB_fast_kernel and the same error in the reference kernel "
                       "(collision.cpp): only a flow test against theory (sound damping) can see it",
        "edits": [edit(FAST, _EVEN_OMEGA, _EVEN_OMEGA.replace(
                           "1.0 + relaxation_.lambda_bulk;", "1.0 + 1.01 * relaxation_.lambda_bulk;")),
                  edit(FAST, _ODD_OMEGA, _ODD_OMEGA.replace(
                           "1.0 + relaxation_.lambda_bulk;", "1.0 + 1.01 * relaxation_.lambda_bulk;")),
                  edit(COLLISION, "(1.0 + relaxation.lambda_bulk) * trace * I",
                       "(1.0 + 1.01 * relaxation.lambda_bulk) * trace * I")],
    },
    {
        "id": "cf2_header",
        "description": "c_f^2 = 1/3 (Eq. 3) 1 % high in D3Q19::cs2: used by Eq. 7's inversion, the "
                       "equilibrium of Eq. 3 (created nodes, initial fluid), the reference kernel "
                       "and the bounce-back mass bookkeeping (the fast kernel has its own 1/3)",
        "edits": [edit(D3Q19, "static constexpr double cs2 = 1.0 / 3.0;",
                       "static constexpr double cs2 = 1.01 / 3.0;")],
    },
    {
        "id": "cf2_fast_pressure",
        "description": "c_f^2 in the equilibrium stress Pi^eq = rho c_f^2 I + rho vv (Eq. 4) of "
                       "the fast kernel 1 % high (sound speed of the production kernel)",
        "edits": [edit(FAST, "const double nxx = pxx - rho * third - uxx;",
                       "const double nxx = pxx - 1.01 * rho * third - uxx;"),
                  edit(FAST, "const double nyy = pyy - rho * third - uyy;",
                       "const double nyy = pyy - 1.01 * rho * third - uyy;"),
                  edit(FAST, "const double nzz = pzz - rho * third - uzz;",
                       "const double nzz = pzz - 1.01 * rho * third - uzz;")],
    },
    {
        "id": "weight_rest_header",
        "description": "D3Q19 rest weight a_0 = 1/3 (Eq. 3) 1 % high in D3Q19::a (rest state of "
                       "the fast kernel, equilibrium, bounce-back, reference kernel)",
        "edits": [edit(D3Q19, "1.0 / 3.0,  1.0 / 18.0, 1.0 / 18.0,",
                       "1.01 / 3.0,  1.0 / 18.0, 1.0 / 18.0,")],
    },
    {
        "id": "weight_diag_fast",
        "description": "D3Q19 {110} weight 1/36 (Eq. 3/6) 1 % high in the fast collision kernel",
        "edits": [edit(FAST, "w_diag = 1.0 / 36.0;", "w_diag = 1.01 / 36.0;")],
    },
    # ---- fluid-solid coupling (Sec. II C, Eqs. 12-16) ---------------------------------------
    {
        "id": "bounce_back_momentum",
        "description": "moving-wall term 2 rho_0 a_i e_i.u_b / c_f^2 of the bounce-back (Eq. 12) "
                       "1 % high in the fast kernel (both half steps)",
        "edits": [edit(FAST, "f_star - 6.0 * rho0 * a * e_dot_v;  // Eq. (12), 1/c_f² = 3",
                       "f_star - 6.06 * rho0 * a * e_dot_v;  // Eq. (12), 1/c_f² = 3"),
                  edit(FAST, "slot(opp(link.direction), link.node) = f_star - 6.0 * rho0 * a * e_dot_v;",
                       "slot(opp(link.direction), link.node) = f_star - 6.06 * rho0 * a * e_dot_v;")],
    },
    {
        "id": "eq14_moving_wall_force",
        "description": "moving-wall term rho_0 a_i e_i.u_b / c_f^2 of the link force (Eq. 14) 1 % "
                       "high in the fast kernel (both half steps)",
        "edits": [edit(FAST,
                       "// Eqs. (14)–(15).\n"
                       "    const double magnitude = 2.0 * (f_star - 3.0 * rho0 * a * e_dot_v) - 2.0 * rest_[i];",
                       "// Eqs. (14)–(15).\n"
                       "    const double magnitude = 2.0 * (f_star - 3.03 * rho0 * a * e_dot_v) - 2.0 * rest_[i];"),
                  edit(FAST,
                       "const double magnitude = 2.0 * (f_star - 3.0 * rho0 * a * e_dot_v) - 2.0 * rest_[i];\n"
                       "    link.force = magnitude * Eigen::Vector3d(e[0], e[1], e[2]);  // Eqs. (14)–(15)",
                       "const double magnitude = 2.0 * (f_star - 3.03 * rho0 * a * e_dot_v) - 2.0 * rest_[i];\n"
                       "    link.force = magnitude * Eigen::Vector3d(e[0], e[1], e[2]);  // Eqs. (14)–(15)")],
    },
    {
        "id": "eq15_equilibrium_subtraction",
        "description": "equilibrium subtraction 2 rho_0 a_i e_i of the link force (Eq. 15) 1 % "
                       "high in the fast kernel (both half steps)",
        "edits": [edit(FAST,
                       "// Eqs. (14)–(15).\n"
                       "    const double magnitude = 2.0 * (f_star - 3.0 * rho0 * a * e_dot_v) - 2.0 * rest_[i];",
                       "// Eqs. (14)–(15).\n"
                       "    const double magnitude = 2.0 * (f_star - 3.0 * rho0 * a * e_dot_v) - 2.02 * rest_[i];"),
                  edit(FAST,
                       "const double magnitude = 2.0 * (f_star - 3.0 * rho0 * a * e_dot_v) - 2.0 * rest_[i];\n"
                       "    link.force = magnitude * Eigen::Vector3d(e[0], e[1], e[2]);  // Eqs. (14)–(15)",
                       "const double magnitude = 2.0 * (f_star - 3.0 * rho0 * a * e_dot_v) - 2.02 * rest_[i];\n"
                       "    link.force = magnitude * Eigen::Vector3d(e[0], e[1], e[2]);  // Eqs. (14)–(15)")],
    },
    {
        "id": "eq13_exponent",
        "description": "exponent of the 1/d^2 weights of Eq. 13 (wall velocity of the links) "
                       "2 -> 2.02; the same weight sums normalise Eq. 16, so its normalisation "
                       "changes with it (as a real bug in link_pass() would)",
        "edits": [edit(COUPLING,
                       "const V4 w = select(d2 <= d2max, 1.0 / d2);  // Eq. (13): 1/d² within D, else +0",
                       "const V4 w = select(d2 <= d2max, 1.0 / " + _POW_V4 + ");  // Eq. (13)")],
    },
    {
        "id": "eq13_exponent_created",
        "description": "exponent of Eq. 13 in the velocity given to a created fluid node "
                       "(eq13_at) 2 -> 2.02",
        "edits": [edit(COUPLING, "const double w = 1.0 / d2;  // Eq. (13)",
                       "const double w = 1.0 / std::pow(d2, 1.01);  // Eq. (13)")],
    },
    {
        "id": "eq16_exponent",
        "description": "exponent of the 1/d^2 weights of Eq. 16 (link force spread to the LSM "
                       "nodes) 2 -> 2.02, normalisation of Eq. 13/16 unchanged",
        "edits": [edit(COUPLING,
                       "const V4 w = select(d2 <= d2max, 1.0 / d2);  // Eq. (16)",
                       "const V4 w = select(d2 <= d2max, 1.0 / " + _POW_V4 + ");  // Eq. (16)")],
    },
    {
        "id": "created_density",
        "description": "density of a created fluid node = mean of its fluid neighbours (Sec. II C) "
                       "1 % high",
        "edits": [edit(COUPLING, "layer_density_[k] = lattice_.mean_neighbour_density(layer_[k]);",
                       "layer_density_[k] = 1.01 * lattice_.mean_neighbour_density(layer_[k]);")],
    },
    {
        "id": "created_density_fallback",
        "description": "rho_0 fallback of mean_neighbour_density() for a node without a fluid "
                       "neighbour 1 % high",
        "edits": [edit(LATTICE, "return count > 0 ? sum / count : reference_density_;",
                       "return count > 0 ? sum / count : 1.01 * reference_density_;")],
    },
    {
        "id": "cover_radius",
        "description": "coverage radius sqrt(3)/2 that turns an LBM node solid (Sec. II C) with "
                       "its square 1 % high (0.75 -> 0.7575)",
        "edits": [edit(COUPLING, "constexpr double kCover2 = 0.75;",
                       "constexpr double kCover2 = 0.7575;")],
    },
    # ---- the exchange between the processes (Fig. 2) ------------------------------------------
    {
        "id": "fluid_force_on_solid",
        "description": "the fluid force of Eq. 16 as the solid applies it (solid_process.cpp) 1 % "
                       "high: action and reaction no longer equal",
        "edits": [edit(SOLID_APP, "external.x[i] = forces[3 * k];",
                       "external.x[i] = 1.01 * forces[3 * k];"),
                  edit(SOLID_APP, "external.y[i] = forces[3 * k + 1];",
                       "external.y[i] = 1.01 * forces[3 * k + 1];"),
                  edit(SOLID_APP, "external.z[i] = forces[3 * k + 2];",
                       "external.z[i] = 1.01 * forces[3 * k + 2];")],
    },
    {
        "id": "wall_velocity_sent",
        "description": "the interface node velocities the solid sends to the fluid (input of "
                       "Eq. 13) 1 % high",
        "edits": [edit(SOLID_APP, "u[3 * k] = v.x[i], u[3 * k + 1] = v.y[i], u[3 * k + 2] = v.z[i];",
                       "u[3 * k] = 1.01 * v.x[i], u[3 * k + 1] = 1.01 * v.y[i], "
                       "u[3 * k + 2] = 1.01 * v.z[i];")],
    },
    # ---- analytic solutions (Appendix B), used by the coupler's report and the tests ---------
    {
        "id": "b23_equation",
        "description": "coefficient s W^2 a b of the numerator of Eq. B23 1 % high",
        "edits": [edit(EQUATIONS, "const double numerator = 1.0 + s * W2 * g.a * g.b;",
                       "const double numerator = 1.0 + 1.01 * s * W2 * g.a * g.b;")],
    },
    {
        "id": "b23_roots",
        "description": "the B23 root finder (vacuo_dimensionless_frequencies) returns roots 1 % "
                       "high (it solves g(W/1.01) = 0)",
        "edits": [edit(MODES,
                       "return scan([=](double W) { return vacuo_b23_residual(W, h_hat, poisson_ratio); },",
                       "return scan([=](double W) { return vacuo_b23_residual(W / 1.01, h_hat, poisson_ratio); },")],
    },
    {
        "id": "b27_equation",
        "description": "density ratio f = rho_s/rho_f in Eq. B27 1 % high",
        "edits": [edit(EQUATIONS,
                       "return gamma * f * spherical_j1(x) * vacuo_b23_residual(Omega, h_hat, poisson_ratio) -",
                       "return gamma * 1.01 * f * spherical_j1(x) * vacuo_b23_residual(Omega, h_hat, poisson_ratio) -")],
    },
    {
        "id": "b27_roots",
        "description": "the B27 root finder (filled_dimensionless_frequencies) returns roots 1 % "
                       "high (it solves g(W/1.01) = 0)",
        "edits": [edit(MODES,
                       "return scan([=](double W) { return filled_b27_residual(W, h_hat, poisson_ratio, gamma, f); },",
                       "return scan([=](double W) { return filled_b27_residual(W / 1.01, h_hat, poisson_ratio, gamma, f); },")],
    },
    {
        "id": "b25_lamb",
        "description": "Lamb's thin-shell frequency Omega_0 (Eq. B25) 1 % high",
        "edits": [edit(MODES, "return std::sqrt(2.0 * (1.0 + nu) * (1.0 - 2.0 * nu)) / (1.0 - nu);",
                       "return 1.01 * std::sqrt(2.0 * (1.0 + nu) * (1.0 - 2.0 * nu)) / (1.0 - nu);")],
    },
    {
        "id": "b30_rigid_cavity",
        "description": "rigid-cavity frequencies j1(omega b/c_f) = 0 (Eq. B30) 1 % high",
        "edits": [edit(MODES, "return to_angular(spherical_j1_zeros(count), sound_speed, radius);",
                       "return to_angular(spherical_j1_zeros(count), 1.01 * sound_speed, radius);")],
    },
    {
        "id": "cf_in_b27_oracle",
        "description": "fluid sound speed c_f = 1/sqrt(3) that the coupler's breathing report "
                       "gives Eq. B27 1 % high",
        "edits": [edit(REPORT, "const double fluid_sound_speed = 1.0 / std::sqrt(3.0);",
                       "const double fluid_sound_speed = 1.01 / std::sqrt(3.0);")],
    },
]

# The walls of paper Sec. III B-C (issue 10).
MUTANTS += [
    {
        "id": "wall_force_eq18",
        "description": "hard-wall force amplitude of Eq. 18, exp(-(r_x - r_x,w)/sigma), 1 % high",
        "edits": [edit(WALL_H, "return epsilon_ * std::exp(-d / sigma_);",
                       "return 1.01 * epsilon_ * std::exp(-d / sigma_);")],
    },
    {
        "id": "wall_range_eq18",
        "description": "decay length sigma in the exponent of Eq. 18 1 % long",
        "edits": [edit(WALL_H, "return epsilon_ * std::exp(-d / sigma_);",
                       "return epsilon_ * std::exp(-d / (1.01 * sigma_));")],
    },
    {
        "id": "wall_force_eq19",
        "description": "Lennard-Jones force -dU/dx of Eq. 19 (24 eps/d) 1 % high",
        "edits": [edit(WALL_H, "return 24.0 * epsilon_ / d * s6 * (2.0 * s6 - 1.0);",
                       "return 24.24 * epsilon_ / d * s6 * (2.0 * s6 - 1.0);")],
    },
    {
        "id": "wall_repulsion_eq19",
        "description": "repulsive r^-12 term of the Eq. 19 force (2 (sigma/d)^12) 1 % high",
        "edits": [edit(WALL_H, "return 24.0 * epsilon_ / d * s6 * (2.0 * s6 - 1.0);",
                       "return 24.0 * epsilon_ / d * s6 * (2.02 * s6 - 1.0);")],
    },
    {
        "id": "wall_contact_eq19",
        "description": "repulsive range r_x,c - r_x,w = 2^(1/6) sigma of Eq. 19's switch 1 % wide",
        "edits": [edit(WALL, "position + std::pow(2.0, 1.0 / 6.0) * sigma;",
                       "position + 1.01 * std::pow(2.0, 1.0 / 6.0) * sigma;")],
    },
    {
        "id": "wall_energy_eq19",
        "description": "adhesive-wall energy 4 eps [(s/d)^12 - (s/d)^6] (Eq. 19) 1 % high",
        "edits": [edit(WALL, "return 4.0 * epsilon_ * s6 * (s6 - 1.0) - energy_shift_;",
                       "return 4.04 * epsilon_ * s6 * (s6 - 1.0) - energy_shift_;")],
    },
    {
        "id": "wall_curvature_eq19",
        "description": "U'' of Eq. 19 (the stiffness of the adaptive substeps and the guard), "
                       "its r^-14 coefficient 156 1 % high",
        "edits": [edit(WALL, "return 4.0 * epsilon_ / (d * d) * s6 * (156.0 * s6 - 42.0);",
                       "return 4.0 * epsilon_ / (d * d) * s6 * (157.56 * s6 - 42.0);")],
    },
]

# Named in issue 13 but not applicable to this tree (listed in the report).
NOT_APPLICABLE = []
