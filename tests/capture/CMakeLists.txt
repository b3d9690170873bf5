exclone_add_test(NAME capture
  SRCS
    c3d_test.cpp
    conformance_test.cpp
    gap_filling_test.cpp
    text_formats_test.cpp
  LINK_LIBS exclone::capture)
