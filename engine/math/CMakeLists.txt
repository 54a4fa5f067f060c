# ptsim_math: linear dilations d(s) = exp(s G_d), the canonical homogeneous norm, ZOH pairs.
add_library(ptsim_math dilation.cpp homogeneous_norm.cpp linalg.cpp zero_order_hold.cpp)
target_include_directories(ptsim_math PUBLIC ${PROJECT_SOURCE_DIR}/engine)
target_link_libraries(ptsim_math PUBLIC Eigen3::Eigen)
ptsim_warnings(ptsim_math)
