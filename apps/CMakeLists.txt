# The exclone binary. Commands are compiled into an OBJECT library so the
# apps tests can call their Run*Impl functions with the registry intact.
add_library(exclone_cli OBJECT
  cli_support.cpp
  command_registry.cpp
  commands/batch.cpp
  commands/bind.cpp
  commands/clone.cpp
  commands/controls.cpp
  commands/convert.cpp
  commands/demo.cpp
  commands/evaluate.cpp
  commands/export.cpp
  commands/import.cpp
  commands/info.cpp
  commands/inspect.cpp
  commands/landmarks.cpp
  commands/orient.cpp
  commands/run.cpp
  commands/solve.cpp
  commands/synth_head.cpp
  commands/synth_recording.cpp
)
target_include_directories(exclone_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(exclone_cli PUBLIC
  exclone::core
  exclone::clone
  exclone::synth
  exclone::controls
  exclone::interchange
  exclone::capture
  exclone::solve
  exclone::pipeline
  CLI11::CLI11
  nlohmann_json::nlohmann_json
)
target_compile_definitions(exclone_cli PRIVATE
  EXCLONE_VERSION="${PROJECT_VERSION}"
  EXCLONE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(EXCLONE_HAVE_VTK)
  target_compile_definitions(exclone_cli PRIVATE EXCLONE_HAVE_VIEWER=1)
  target_sources(exclone_cli PRIVATE commands/render.cpp commands/view.cpp
                                     view_scene.cpp)
  target_link_libraries(exclone_cli PUBLIC exclone::viewer)
  if(EXCLONE_HAVE_OPENCV)
    # Video output of `exclone render` (OpenCV stays out of viewer/).
    target_link_libraries(exclone_cli PRIVATE opencv_core opencv_imgproc
                                              opencv_videoio)
  endif()
endif()
if(EXCLONE_HAVE_OPENCV)
  target_compile_definitions(exclone_cli PRIVATE EXCLONE_HAVE_OPENCV=1)
  # `exclone track` exists only when video capture is built.
  target_sources(exclone_cli PRIVATE commands/track.cpp
                                     commands/solve_monocular.cpp
                                     commands/video_eval.cpp)
  target_link_libraries(exclone_cli PUBLIC exclone::capture_video)
  if(EXCLONE_HAVE_VTK)
    # Rendered test recordings need both the viewer and the video writer.
    target_sources(exclone_cli PRIVATE commands/synth_video.cpp
                                       commands/video_sheet.cpp)
  endif()
endif()
exclone_set_warnings(exclone_cli)

add_executable(exclone exclone.cpp)
target_compile_definitions(exclone PRIVATE EXCLONE_VERSION="${PROJECT_VERSION}")
target_link_libraries(exclone PRIVATE exclone_cli)
exclone_set_warnings(exclone)

