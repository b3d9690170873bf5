exclone_add_test(NAME core
  SRCS
    markers_test.cpp
  LINK_LIBS exclone::core)
