# Shot storage (one HDF5 file per shot, shot_store.h) and shot.data's encodings
# (array_encoding.h), built into cup_daemon. Included from daemon/CMakeLists.txt; paths are taken
# from this file's folder so that it does not matter which directory includes it.
include_guard(GLOBAL)

target_sources(cup_daemon PRIVATE
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/atomic_file.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/base64.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/chunk_codec.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/data_dir_lock.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/encoded_array.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/hdf5_guard.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/montage.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/npy.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/png.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/shot_file_reader.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/shot_file_writer.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/shot_id.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/shot_index.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/shot_store.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/storage/store_scan.cpp
)
target_link_libraries(cup_daemon PRIVATE HDF5::HDF5 ZLIB::ZLIB opencv_imgcodecs opencv_core)
