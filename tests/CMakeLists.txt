# Test suite. Each component owns a subdirectory; lbmlsm_add_gtest() registers one GoogleTest
# executable with ctest (one ctest entry per test case via gtest_discover_tests).
include(GoogleTest)

# lbmlsm_add_gtest(NAME SOURCES... LIBS targets... [LABELS labels...])
function(lbmlsm_add_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} PROPERTIES LABELS "${ARG_LABELS}" DISCOVERY_TIMEOUT 60)
endfunction()

foreach(component common solid analysis fluid coupled coupler integration)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
