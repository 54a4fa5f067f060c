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
