# Tests mirror engine/: tests/<module>/ holds the tests of engine/<module>/.
include(GoogleTest)

# ptsim_add_test(NAME <target> SOURCES <files...> LIBS <targets...>)
function(ptsim_add_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${T_NAME} PRIVATE PTSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             PTSIM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  ptsim_warnings(${T_NAME})
  gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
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
add_subdirectory(tools)
