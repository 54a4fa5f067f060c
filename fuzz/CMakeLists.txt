# fuzz/: libFuzzer targets on ptsim's two text parsers, the scenario loader (and its strict YAML
# layer alone) and the matrix literal parser of `ptsim design`, and on loader -> design -> certificate (closed_loop_spec), with the
# replay of their seeds and regression cases (fuzz/README.md).
#
#  * PTSIM_BUILD_TESTS (gcc, CI): fuzz_replay_<target> = the same target source + replay_main.cpp,
#    run by CTest over the seed folders and fuzz/regressions/<target>/.
#  * PTSIM_BUILD_FUZZ (clang only, tools/fuzz): fuzz_<target> linked with libFuzzer; the engine
#    libraries the targets use are rebuilt with coverage, AddressSanitizer and UBSan.

# Each target: its source fuzz_<name>.cpp, the engine library it links, its seed folders.
# ptsim_io: matrix_text.cpp is all that is linked from it (no HDF5, which is ptsim_hdf5).
set(PTSIM_FUZZ_TARGETS yaml_reader scenario_loader matrix_text closed_loop_spec)
set(PTSIM_FUZZ_LIB_yaml_reader ptsim_yaml_reader)
set(PTSIM_FUZZ_LIB_scenario_loader ptsim_scenario)
set(PTSIM_FUZZ_LIB_closed_loop_spec ptsim_scenario)
set(PTSIM_FUZZ_LIB_matrix_text ptsim_io)
set(PTSIM_FUZZ_SEEDS_scenario_loader ${PROJECT_SOURCE_DIR}/scenarios
    ${PROJECT_SOURCE_DIR}/tests/data/bad)
set(PTSIM_FUZZ_SEEDS_closed_loop_spec ${PTSIM_FUZZ_SEEDS_scenario_loader})
set(PTSIM_FUZZ_SEEDS_yaml_reader ${PTSIM_FUZZ_SEEDS_scenario_loader})
set(PTSIM_FUZZ_SEEDS_matrix_text ${CMAKE_CURRENT_SOURCE_DIR}/corpus/matrix_text
    ${PROJECT_SOURCE_DIR}/tests/data/bad)

if(PTSIM_BUILD_TESTS)
  # The replay driver's own check (replay_selftest_target.cpp): an input the target rejects with
  # an InputError passes; one on which it throws something else, aborts or hangs fails the run,
  # and so does a missing folder. WILL_FAIL: those four tests pass only if the replay fails.
  add_executable(fuzz_replay_selftest replay_main.cpp replay_selftest_target.cpp)
  target_link_libraries(fuzz_replay_selftest PRIVATE ptsim_math)
  ptsim_warnings(fuzz_replay_selftest)
  set(selftest_dir ${CMAKE_CURRENT_SOURCE_DIR}/corpus/selftest)
  add_test(NAME fuzz_replay_selftest_ok COMMAND fuzz_replay_selftest ${selftest_dir}/ok)
  add_test(NAME fuzz_replay_selftest_throw COMMAND fuzz_replay_selftest ${selftest_dir}/throw)
  add_test(NAME fuzz_replay_selftest_abort COMMAND fuzz_replay_selftest ${selftest_dir}/abort)
  add_test(NAME fuzz_replay_selftest_hang COMMAND fuzz_replay_selftest ${selftest_dir}/hang)
  add_test(NAME fuzz_replay_selftest_missing COMMAND fuzz_replay_selftest ${selftest_dir}/missing)
  set_tests_properties(fuzz_replay_selftest_ok PROPERTIES TIMEOUT 60)
  set_tests_properties(fuzz_replay_selftest_throw fuzz_replay_selftest_abort
                       fuzz_replay_selftest_hang fuzz_replay_selftest_missing
                       PROPERTIES WILL_FAIL TRUE TIMEOUT 60)
  # The hang's self-test needs only that the limit fires, not its default length (10 s of busy
  # loop per suite); a bad value of the variable is its own failing self-test.
  set_tests_properties(fuzz_replay_selftest_hang PROPERTIES ENVIRONMENT PTSIM_REPLAY_TIMEOUT_SECONDS=1)
  add_test(NAME fuzz_replay_selftest_bad_timeout COMMAND fuzz_replay_selftest ${selftest_dir}/ok)
  set_tests_properties(fuzz_replay_selftest_bad_timeout PROPERTIES
                       ENVIRONMENT PTSIM_REPLAY_TIMEOUT_SECONDS=0 WILL_FAIL TRUE TIMEOUT 60)

  foreach(t IN LISTS PTSIM_FUZZ_TARGETS)
    add_executable(fuzz_replay_${t} fuzz_${t}.cpp replay_main.cpp)
    target_link_libraries(fuzz_replay_${t} PRIVATE ${PTSIM_FUZZ_LIB_${t}})
    ptsim_warnings(fuzz_replay_${t})
    add_test(NAME fuzz_replay_${t}
             COMMAND fuzz_replay_${t} ${PTSIM_FUZZ_SEEDS_${t}}
                     ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    set_tests_properties(fuzz_replay_${t} PROPERTIES TIMEOUT 300)
  endforeach()
endif()

if(PTSIM_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PTSIM_BUILD_FUZZ needs clang (libFuzzer): configure with CC=clang-14 "
                        "CXX=clang++-14, as tools/fuzz does")
  endif()
  # UBSan does not recover, so undefined behaviour is a crash that libFuzzer saves as a finding.
  set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined)
  # The engine libraries the targets link are compiled with coverage feedback (fuzzer-no-link)
  # and the sanitizers; whatever links them also links the sanitizer runtimes.
  foreach(lib ptsim_math ptsim_design ptsim_plant ptsim_control ptsim_simulation ptsim_yaml_reader
              ptsim_scenario ptsim_io)
    target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link ${sanitizers}
                           -fno-omit-frame-pointer)
    target_link_options(${lib} INTERFACE ${sanitizers})
  endforeach()
  foreach(t IN LISTS PTSIM_FUZZ_TARGETS)
    add_executable(fuzz_${t} fuzz_${t}.cpp)
    target_link_libraries(fuzz_${t} PRIVATE ${PTSIM_FUZZ_LIB_${t}})
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer ${sanitizers}
                           -fno-omit-frame-pointer)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer ${sanitizers})
    ptsim_warnings(fuzz_${t})
  endforeach()
endif()
