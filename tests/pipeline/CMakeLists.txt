exclone_add_test(NAME pipeline
  SRCS pipeline_test.cpp face_binding_test.cpp
  LINK_LIBS exclone::pipeline exclone_cli
  INCLUDE_DIRS ${PROJECT_SOURCE_DIR}/tests/apps
  XVFB)
