# exclone::viewer — offscreen rendering and the interactive viewer.
# VTK (and X11, for the display check) are PRIVATE: no VTK header appears
# under viewer/include, so users of the viewer only see core types.
find_package(X11 REQUIRED)
exclone_add_library(NAME viewer
  SRCS
    src/display.cpp
    src/offscreen_renderer.cpp
    src/scene.cpp
    src/scene_files.cpp
    src/scene_pipeline.cpp
    src/viewer.cpp
  PUBLIC_LINK_LIBS exclone::core
  PRIVATE_LINK_LIBS
    ${VTK_LIBRARIES}
    X11::X11
    nlohmann_json::nlohmann_json
)
# Registers VTK's object factories (OpenGL2 render window, FreeType text)
# for this target; without it vtkRenderWindow::New() returns nothing.
vtk_module_autoinit(TARGETS exclone_viewer MODULES ${VTK_LIBRARIES})
