exclone_add_test(NAME controls
  SRCS
    intensity_test.cpp
    mixing_test.cpp
    temporal_test.cpp
  LINK_LIBS exclone::controls)
