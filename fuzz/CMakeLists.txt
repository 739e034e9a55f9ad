# libFuzzer targets for the scene parser and the message decoders (LBMLSM_FUZZ=ON, clang only;
# fuzz/run_fuzzers.sh builds them in their own build directory and runs them for a bounded
# time). Never part of the normal build, the test suite or CI.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "LBMLSM_FUZZ=ON needs clang's libFuzzer: configure with "
                      "-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang (fuzz/run_fuzzers.sh does)")
endif()
foreach(target fuzz_scene fuzz_participant_request fuzz_coupler_reply)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE lbmlsm::coupling)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
add_executable(fuzz_seeds fuzz_seeds.cpp)
target_link_libraries(fuzz_seeds PRIVATE lbmlsm::coupling)
