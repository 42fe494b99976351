cup_add_test_executable(core_tests unit
    SOURCES
        error_test.cpp
        cube_test.cpp
        lightspring_test.cpp
        mask_test.cpp
        operator_test.cpp
        tv_denoiser_test.cpp
        cnn_denoiser_test.cpp
        view_cycling_denoiser_test.cpp
        joint_tv_denoiser_test.cpp
        light_spring_prior_test.cpp
        solver_test.cpp
        metrics_test.cpp
        rotation_analysis_test.cpp
        calibration_test.cpp
        mask_affine_calibration_test.cpp
        model_fit_test.cpp
        model_fit_structure_test.cpp
        shot_analysis_test.cpp
        sweep_fit_test.cpp
        photon_transfer_test.cpp
        shot_processing_test.cpp
        time_axis_test.cpp
    LIBS cup::core)
