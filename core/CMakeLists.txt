# cup_core: physics, operators, solvers, denoisers, metrics. No I/O, no threads of its own
# (OpenMP inside kernels only).
add_library(cup_core STATIC
    src/error.cpp
    src/cube.cpp
    src/mask.cpp
    src/lightspring.cpp
    src/shot_processing.cpp
    src/cup_operator.cpp
    src/sci_operator.cpp
    src/tv_denoiser.cpp
    # denoise: the learned FFDNet denoiser (OpenCV DNN), its tiling, where its model lives, and
    # the dihedral views PnP cycles it through
    src/denoise/cnn_denoiser.cpp
    src/denoise/tile_plan.cpp
    src/denoise/model_path.cpp
    src/denoise/view_cycling_denoiser.cpp
    src/denoise/joint_tv_denoiser.cpp
    src/solver_params.cpp
    src/solver_common.cpp
    src/iterate_mean.cpp
    src/gap_solver.cpp
    src/admm_solver.cpp
    src/solver_registry.cpp
    src/metrics.cpp
    # analysis: the two routes to Ω and the calibrations they use
    src/analysis/rotation_analysis.cpp
    src/analysis/otsu_threshold.cpp
    src/analysis/angular_harmonics.cpp
    src/analysis/log_polar_matcher.cpp
    src/analysis/angle_line_fit.cpp
    src/analysis/calibration.cpp
    src/analysis/robust_stats.cpp
    src/analysis/gaussian_spot_fit.cpp
    src/analysis/psf_estimate.cpp
    src/analysis/deconvolution.cpp
    src/analysis/imaging_kernel.cpp
    src/analysis/mask_calibration.cpp
    src/analysis/mask_affine_fit.cpp
    src/analysis/model_fit.cpp
    src/analysis/model_fit_parameters.cpp
    src/analysis/model_fit_input.cpp
    src/analysis/model_fit_temporal.cpp
    src/analysis/model_fit_spatial.cpp
    src/analysis/model_fit_forward.cpp
    src/analysis/model_fit_start.cpp
    src/analysis/model_fit_solver.cpp
    src/analysis/model_fit_covariance.cpp
    src/analysis/model_fit_report.cpp
    src/analysis/model_fit_structure.cpp
    src/analysis/model_fit_stages.cpp
    src/analysis/shot_analysis.cpp
    src/analysis/sweep_fit.cpp
    src/analysis/light_spring_prior.cpp
    src/analysis/photon_transfer.cpp
    src/analysis/time_axis.cpp
    src/analysis/time_axis_calibration.cpp
)
add_library(cup::core ALIAS cup_core)
target_include_directories(cup_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# OpenCV and Ceres stay private: their headers appear only in core/src/analysis.
target_link_libraries(cup_core PUBLIC OpenMP::OpenMP_CXX
                      PRIVATE ${OpenCV_LIBS} Ceres::ceres cup::warnings)
target_include_directories(cup_core SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
# The committed model's folder, for this one file only (a change does not rebuild the core).
set_source_files_properties(src/denoise/model_path.cpp PROPERTIES
    COMPILE_DEFINITIONS "CUP_MODELS_DIR=\"${CMAKE_CURRENT_SOURCE_DIR}/models\"")
