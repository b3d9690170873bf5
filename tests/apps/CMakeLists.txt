exclone_add_test(NAME apps
  SRCS
    capture_commands_test.cpp
    cli_test.cpp
    interchange_cli_test.cpp
    synth_head_cli_test.cpp
  LINK_LIBS exclone_cli)

if(EXCLONE_HAVE_VTK)
  # `exclone view` scenes: live cloning, deformed source, markers, and the
  # landmark editing loop driven by recorded events (renders: XVFB).
  exclone_add_test(NAME apps_viewer XVFB
    SRCS
      view_scene_test.cpp
      ${PROJECT_SOURCE_DIR}/tests/clone/test_heads.cpp
    LINK_LIBS exclone_cli nlohmann_json::nlohmann_json
    INCLUDE_DIRS ${PROJECT_SOURCE_DIR}/tests/clone)
endif()
