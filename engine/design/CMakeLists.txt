# ptsim_design: the gains of Theorem 1 (parts 1-2) and their certificate.
add_library(ptsim_design prescribed_time_design.cpp certificate.cpp lmi_sdp.cpp paper_example.cpp
            lyapunov_rounding.cpp)
target_link_libraries(ptsim_design PUBLIC ptsim_math PRIVATE csdp::csdp)
ptsim_warnings(ptsim_design)
