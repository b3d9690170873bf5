# Rendering tests run under `xvfb-run -a` (XVFB), and skip with a message
# when no display can be opened.
exclone_add_test(NAME viewer XVFB
  SRCS
    pinhole_test.cpp
    render_test.cpp
    scene_files_test.cpp
    scene_test.cpp
    viewer_test.cpp
  LINK_LIBS exclone::viewer)
