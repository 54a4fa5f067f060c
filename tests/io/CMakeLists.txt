ptsim_add_test(NAME io_tests SOURCES matrix_text_test.cpp LIBS ptsim_io)
