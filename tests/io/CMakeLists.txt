ptsim_add_test(NAME io_tests SOURCES matrix_text_test.cpp LIBS ptsim_io)
ptsim_add_test(NAME hdf5_tests SOURCES run_file_test.cpp LIBS ptsim_hdf5)
