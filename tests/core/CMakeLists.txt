exclone_add_test(NAME core
  SRCS
    animation_test.cpp
    io_shared_data_test.cpp
    io_test.cpp
    markers_test.cpp
  LINK_LIBS exclone::core)
