# ptsim_control: the feedback laws u_pt, u_ct, u_fxt (eqs. PT_hom_control, PT_hom_control_robust,
# FxT_hom_control), their Filippov set at the origin (eq. Filippov_regularization) and baselines.
add_library(ptsim_control controller.cpp homogeneous_flow.cpp sampled_feedback.cpp)
target_link_libraries(ptsim_control PUBLIC ptsim_math)
ptsim_warnings(ptsim_control)
