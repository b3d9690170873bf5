# The exclone binary. Commands are compiled into an OBJECT library so the
# apps tests can call their Run*Impl functions with the registry intact.
add_library(exclone_cli OBJECT
  command_registry.cpp
  cli_support.cpp
  commands/controls.cpp
  commands/export.cpp
  commands/import.cpp
  commands/info.cpp
  commands/synth_head.cpp
)
target_include_directories(exclone_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(exclone_cli PUBLIC
  exclone::core
  exclone::synth
  exclone::controls
  exclone::interchange
  CLI11::CLI11
  nlohmann_json::nlohmann_json
)
target_compile_definitions(exclone_cli PRIVATE
  EXCLONE_VERSION="${PROJECT_VERSION}")
if(EXCLONE_HAVE_VTK)
  target_compile_definitions(exclone_cli PRIVATE EXCLONE_HAVE_VIEWER=1)
endif()
if(EXCLONE_HAVE_OPENCV)
  target_compile_definitions(exclone_cli PRIVATE EXCLONE_HAVE_OPENCV=1)
endif()
exclone_set_warnings(exclone_cli)

add_executable(exclone exclone.cpp)
target_compile_definitions(exclone PRIVATE EXCLONE_VERSION="${PROJECT_VERSION}")
target_link_libraries(exclone PRIVATE exclone_cli)
exclone_set_warnings(exclone)
