# Tests of the tools: tools/ptsim_files.py (the shared readers and style), tools/ptsim_plot.py
# (figures), tools/sweep_plots.py, tools/make_results and tools/results_table.py (the results
# report). They run the real ptsim program and /usr/bin/python3 (numpy, h5py,
# matplotlib); exit code 77 means skipped (a Python module is missing).
set(PTSIM_PYTHON /usr/bin/python3)
# COST: seconds in Release, measured (why: ptsim_add_test in tests/CMakeLists.txt).

# The sanitizer suite (PTSIM_SANITIZE) runs only test_plot_command, the test of the ptsim program's
# `plot` subcommand (the success path and a missing file): the other tests check the figures of
# tools/ptsim_plot.py, Python that the sanitizers do not instrument, and the command tests run
# `ptsim run` on the same scenarios (all of it took 25 s there, its second-longest entry).
set(plot_filter)
if(PTSIM_SANITIZE)
  set(plot_filter -k test_plot_command)
endif()
add_test(NAME tools_ptsim_plot
         COMMAND ${PTSIM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/ptsim_plot_test.py
                 --ptsim $<TARGET_FILE:ptsim> --source-dir ${PROJECT_SOURCE_DIR}
                 --plot-command ${plot_filter})
# 600 s: the inspected figures are drawn to measure legend and tick-label boxes (minutes on a
# busy 2-core machine).
set_tests_properties(tools_ptsim_plot PROPERTIES COST 21 TIMEOUT 600 SKIP_RETURN_CODE 77)

add_test(NAME tools_ptsim_files
         COMMAND ${PTSIM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/ptsim_files_test.py
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(tools_ptsim_files PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)

add_test(NAME tools_make_results_smoke
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/make_results_test.sh $<TARGET_FILE:ptsim>
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(tools_make_results_smoke PROPERTIES COST 9 TIMEOUT 300)

add_test(NAME tools_sweep_plots
         COMMAND ${PTSIM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sweep_plots_test.py
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(tools_sweep_plots PROPERTIES COST 16 TIMEOUT 300 SKIP_RETURN_CODE 77)

add_test(NAME tools_accuracy_study
         COMMAND ${PTSIM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/accuracy_study_test.py
                 $<TARGET_FILE:ptsim> ${PROJECT_SOURCE_DIR})
set_tests_properties(tools_accuracy_study PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)

# Names of internal linkage defined twice in one target (tools/check_unity_names.py): legal file
# by file, a compile error in the sanitizer suite's unity build. The listing of every target's
# sources is written once all targets exist (deferred to the end of the top-level directory).
function(ptsim_collect_targets dir out)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(sub IN LISTS subdirs)
    ptsim_collect_targets(${sub} sub_targets)
    list(APPEND targets ${sub_targets})
  endforeach()
  set(${out} ${targets} PARENT_SCOPE)
endfunction()
function(ptsim_write_unity_listing)
  ptsim_collect_targets(${PROJECT_SOURCE_DIR} targets)
  set(listing "")
  foreach(t IN LISTS targets)
    get_target_property(type ${t} TYPE)
    if(NOT type MATCHES "^(EXECUTABLE|STATIC_LIBRARY|SHARED_LIBRARY|MODULE_LIBRARY|OBJECT_LIBRARY)$")
      continue()
    endif()
    get_target_property(sources ${t} SOURCES)
    get_target_property(source_dir ${t} SOURCE_DIR)
    set(files "")
    foreach(s IN LISTS sources)
      if(s MATCHES "\\$<")
        continue()
      endif()
      cmake_path(ABSOLUTE_PATH s BASE_DIRECTORY ${source_dir} OUTPUT_VARIABLE abs)
      list(APPEND files ${abs})
    endforeach()
    string(APPEND listing "${t}\t${files}\n")
  endforeach()
  file(WRITE ${PROJECT_BINARY_DIR}/unity_sources.txt "${listing}")
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL ptsim_write_unity_listing)
add_test(NAME tools_unity_names
         COMMAND ${PTSIM_PYTHON} ${PROJECT_SOURCE_DIR}/tools/check_unity_names.py
                 ${PROJECT_BINARY_DIR}/unity_sources.txt)
add_test(NAME tools_unity_names_self_test
         COMMAND ${PTSIM_PYTHON} ${PROJECT_SOURCE_DIR}/tools/check_unity_names.py --self-test)
