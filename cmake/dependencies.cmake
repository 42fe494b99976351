# Every third-party package the project links, found once here (installed by scripts/setup).
find_package(PkgConfig REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Threads REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)   # matio ships no CMake config
if(CUP_BUILD_TESTS)
    find_package(GTest REQUIRED)
    include(GoogleTest)
endif()
if(CUP_BUILD_BENCH)
    find_package(benchmark REQUIRED)
endif()
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs dnn)
find_package(Ceres REQUIRED)
# Shot files (daemon/storage.cmake). HDF5::HDF5 covers C and C++; FindHDF5 needs C enabled.
find_package(HDF5 REQUIRED COMPONENTS C CXX)
# Shot files' chunks are deflated by cupd itself (a faster strategy than HDF5's filter uses).
find_package(ZLIB REQUIRED)
