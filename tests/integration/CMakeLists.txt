# End-to-end tests: the real processes launched through scripts/lbmlsm.
set(LBMLSM_INTEGRATION_ENV "LBMLSM_BUILD_DIR=${CMAKE_BINARY_DIR}" "OMP_WAIT_POLICY=passive")
# One script per line (new tests at the end of the list), so parallel branches merge cleanly.
foreach(script
    test_launcher.py
    test_breathing_vacuo.py
    test_protocol.py
    test_fluid_process.py
    test_breathing_filled.py
    test_restart.py
    test_failures.py
    test_python_participant.py
    test_conformance.py
    test_record_replay.py
    test_trace_robustness.py
    test_breathing_branches.py
    test_protocol_page.py
    test_convergence_study.py
    test_render_snapshot.py
    test_raw_frames.py
    test_bench_coupled.py
    test_moving_capsule.py
    test_bad_input.py
    test_guards.py
    test_surface_correction.py
    test_security.py
    test_wall.py
    test_impact_figure.py
    test_shared_arrays.py
    test_stability_study.py
    test_bench_sphere.py
    test_implicit_coupling.py
    test_light_shell_step_mean.py
    )
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME integration.${name}
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/${script} -v)
  set_tests_properties(integration.${name} PROPERTIES
    ENVIRONMENT "${LBMLSM_INTEGRATION_ENV}" LABELS integration TIMEOUT 600)
endforeach()
