exclone_add_test(NAME capture_video
  SRCS
    assignment_test.cpp
    camera_test.cpp
    face_landmarks_test.cpp
    marker_tracking_test.cpp
    track_session_test.cpp
    triangulation_test.cpp
    video_io_test.cpp
  LINK_LIBS
    exclone::capture_video exclone::capture opencv_core opencv_imgproc opencv_videoio
    opencv_calib3d nlohmann_json::nlohmann_json
  INCLUDE_DIRS ${PROJECT_SOURCE_DIR}/capture_video/src ${OpenCV_INCLUDE_DIRS})
