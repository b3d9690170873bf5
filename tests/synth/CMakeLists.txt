exclone_add_test(NAME synth
  SRCS
    procedural_head_test.cpp
    expressions_test.cpp
    head_export_test.cpp
    synthetic_recording_test.cpp
  LINK_LIBS exclone::synth nlohmann_json::nlohmann_json)
