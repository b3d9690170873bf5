exclone_add_test(NAME apps
  SRCS
    capture_commands_test.cpp
    cli_test.cpp
    interchange_cli_test.cpp
    solve_cli_test.cpp
    synth_head_cli_test.cpp
  LINK_LIBS exclone_cli nlohmann_json::nlohmann_json)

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

# `exclone batch --shard i/N` as a two-task Slurm job array on a one-node
# cluster started by scripts/slurm-local; the shards' outputs must equal a
# local run byte for byte. Skips (exit 77) where Slurm cannot start.
add_test(NAME apps.SlurmShards.ArrayEqualsLocalRun
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_shard_test.sh
          $<TARGET_FILE:exclone> ${PROJECT_SOURCE_DIR}
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(apps.SlurmShards.ArrayEqualsLocalRun PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS apps)

# Rendered video sessions: viewer (VTK) + capture_video (OpenCV), under
# xvfb-run; skipped with a message without a display.
if(EXCLONE_HAVE_VTK AND EXCLONE_HAVE_OPENCV)
  exclone_add_test(NAME apps_video XVFB
    SRCS video_session_test.cpp
    LINK_LIBS exclone_cli)
endif()
