# exclone::synth — the built-in procedural heads (analytic surface, regular
# and jittered tessellations, analytic expressions, landmarks) and synthetic
# marker recordings. Depends on core only.
exclone_add_library(NAME synth
  SRCS
    src/expressions.cpp
    src/head_export.cpp
    src/head_model.cpp
    src/landmarks.cpp
    src/procedural_head.cpp
    src/synthetic_recording.cpp
  PUBLIC_LINK_LIBS exclone::core
  PRIVATE_LINK_LIBS nlohmann_json::nlohmann_json
)
