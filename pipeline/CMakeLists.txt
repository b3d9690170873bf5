# exclone::pipeline — the end-to-end jobs behind `exclone run`, `exclone
# batch` and `exclone demo`: built-in or file inputs, the solve → operator →
# clone stages with a content-keyed operator cache, parallel sharded batches
# with resumable outputs, reports and contact sheets.
# Depends on everything below it; the viewer is optional (contact sheets are
# then skipped with a message), linked PRIVATE so VTK never leaks.
set(srcs
  src/batch.cpp
  src/contact_sheet.cpp
  src/face_binding.cpp
  src/inputs.cpp
  src/run.cpp
  src/stages.cpp
)
find_package(Threads REQUIRED)
exclone_add_library(NAME pipeline
  SRCS ${srcs}
  PUBLIC_LINK_LIBS exclone::core exclone::capture exclone::solve
                   exclone::clone exclone::synth
  PRIVATE_LINK_LIBS exclone::interchange nlohmann_json::nlohmann_json
                    Threads::Threads
)
if(EXCLONE_HAVE_VTK)
  target_link_libraries(exclone_pipeline PRIVATE exclone::viewer)
  target_compile_definitions(exclone_pipeline PRIVATE
    EXCLONE_PIPELINE_HAVE_VIEWER=1)
endif()
