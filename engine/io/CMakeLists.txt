# ptsim_io: text and JSON formats of matrices and designs (HDF5 output comes with the simulator).
add_library(ptsim_io matrix_text.cpp design_report.cpp)
target_link_libraries(ptsim_io PUBLIC ptsim_design nlohmann_json::nlohmann_json)
ptsim_warnings(ptsim_io)

# ptsim_hdf5: the HDF5 run file (run_file.hpp) on a small RAII layer over the HDF5 C API
# (hdf5_file.hpp), and the sweep file (sweep_file.hpp). Depends on simulation only through the
# header-only RunResult.
add_library(ptsim_hdf5 hdf5_file.cpp run_file.cpp sweep_file.cpp)
if(TARGET hdf5::hdf5)
  target_link_libraries(ptsim_hdf5 PUBLIC ptsim_io hdf5::hdf5)
else()
  target_include_directories(ptsim_hdf5 PUBLIC ${HDF5_INCLUDE_DIRS})
  target_compile_definitions(ptsim_hdf5 PUBLIC ${HDF5_DEFINITIONS})
  target_link_libraries(ptsim_hdf5 PUBLIC ptsim_io ${HDF5_C_LIBRARIES})
endif()
ptsim_warnings(ptsim_hdf5)
