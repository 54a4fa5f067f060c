# Tests mirror engine/: tests/<module>/ holds the tests of engine/<module>/.
include(GoogleTest)

# Precompiled headers (top-level CMakeLists.txt): one for all test programs, with GoogleTest and
# GoogleMock, made by an empty program compiled like them (executables: -fPIE; the macros the
# tests add, PTSIM_SOURCE_DIR and the like, are not read by these headers, so GCC accepts them).
if(PTSIM_PRECOMPILED_HEADERS)
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/ptsim_test_pch.cpp "int main() { return 0; }\n")
  add_executable(ptsim_test_pch ${CMAKE_CURRENT_BINARY_DIR}/ptsim_test_pch.cpp)
  target_link_libraries(ptsim_test_pch PRIVATE ptsim_math GTest::gtest GTest::gmock)
  ptsim_warnings(ptsim_test_pch)
  target_precompile_headers(ptsim_test_pch PRIVATE ${PTSIM_PCH_HEADERS} <gtest/gtest.h>
                            <gmock/gmock.h>)
endif()

# ptsim_add_test(NAME <target> SOURCES <files...> LIBS <targets...> [COST <seconds>])
# COST: the CTest cost of each of its tests, for the programs with the longest tests (seconds in
# Release, measured). ctest -j runs the costliest first; a fresh clone (CI) has no
# Testing/Temporary/CTestCostData.txt yet, and without COST it would start them in declaration
# order, the command tests last, where a long one leaves the other core idle at the end.
function(ptsim_add_test)
  cmake_parse_arguments(T "" "NAME;COST" "SOURCES;LIBS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${T_NAME} PRIVATE PTSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             PTSIM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  ptsim_warnings(${T_NAME})
  if(PTSIM_PRECOMPILED_HEADERS)
    target_precompile_headers(${T_NAME} REUSE_FROM ptsim_test_pch)
  endif()
  set(cost)
  if(T_COST)
    set(cost COST ${T_COST})
  endif()
  gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ${cost})
endfunction()

add_subdirectory(math)
add_subdirectory(design)
add_subdirectory(plant)
add_subdirectory(control)
add_subdirectory(simulation)
add_subdirectory(scenario)
add_subdirectory(sweep)
add_subdirectory(io)
add_subdirectory(cli)
add_subdirectory(scenarios)
add_subdirectory(tools)
add_subdirectory(python)
