exclone_add_test(NAME apps
  SRCS
    capture_commands_test.cpp
    cli_test.cpp
    interchange_cli_test.cpp
    synth_head_cli_test.cpp
  LINK_LIBS exclone_cli)

# Rendered video sessions: viewer (VTK) + capture_video (OpenCV), under
# xvfb-run; skipped with a message without a display.
if(EXCLONE_HAVE_VTK AND EXCLONE_HAVE_OPENCV)
  exclone_add_test(NAME apps_video XVFB
    SRCS video_session_test.cpp
    LINK_LIBS exclone_cli)
endif()
