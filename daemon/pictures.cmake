# The pictures an operator looks at (daemon/src/pictures/): a shot's montage, angle plot and
# streak image, drawn in the background after the save and served by shot.data; the sweep plot.
# Included from daemon/CMakeLists.txt; paths are taken from this file's folder.
include_guard(GLOBAL)

target_sources(cup_daemon PRIVATE
    ${CMAKE_CURRENT_LIST_DIR}/src/pictures/angle_plot.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/pictures/frame_montage.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/pictures/picture_png.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/pictures/picture_service.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/pictures/plot_canvas.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/pictures/shot_pictures.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/pictures/streak_image.cpp
    ${CMAKE_CURRENT_LIST_DIR}/src/pictures/sweep_plot.cpp
)
target_link_libraries(cup_daemon PRIVATE opencv_imgproc opencv_imgcodecs opencv_core)
