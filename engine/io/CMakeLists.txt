# ptsim_io: text and JSON formats of matrices and designs (HDF5 output comes with the simulator).
add_library(ptsim_io matrix_text.cpp design_report.cpp)
target_link_libraries(ptsim_io PUBLIC ptsim_design nlohmann_json::nlohmann_json)
ptsim_warnings(ptsim_io)
