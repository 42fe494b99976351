# The daemon's pieces in process: shot storage and shot.data's encodings (more to come).
# The storage tests reach the private headers of daemon/src/storage/ on purpose: the chunk
# codec and the id rules are worth testing on their own.
cup_add_test_executable(daemon_tests unit
    SOURCES
        array_encoding_test.cpp
        storage_internals_test.cpp
        shot_store_test.cpp
        shot_fixtures.cpp
        sweep_plan_test.cpp
        sweep_points_test.cpp
        sweep_record_test.cpp
        sweep_state_test.cpp
        pictures_test.cpp
        job_runner_test.cpp
        dispatcher_test.cpp
        config_limits_test.cpp
    LIBS cup::daemon opencv_imgproc opencv_imgcodecs opencv_core)
target_include_directories(daemon_tests PRIVATE ${CMAKE_SOURCE_DIR}/daemon/src/storage
                                                ${CMAKE_SOURCE_DIR}/daemon/src/sweep
                                                ${CMAKE_SOURCE_DIR}/daemon/src/pictures)

# h5py and numpy (Debian's, seen only by /usr/bin/python3) read back what the C++ side wrote.
add_executable(shot_file_fixture shot_file_fixture.cpp shot_fixtures.cpp)
target_link_libraries(shot_file_fixture PRIVATE cup::daemon cup::warnings)
add_test(NAME daemon.ShotFilesReadByH5py
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/read_shot_files.py
                 $<TARGET_FILE:shot_file_fixture>)
set_tests_properties(daemon.ShotFilesReadByH5py PROPERTIES LABELS unit SKIP_RETURN_CODE 77)
