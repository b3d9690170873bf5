exclone_add_test(NAME interchange
  SRCS
    mdd_test.cpp
    dense_basis_test.cpp
    gltf_export_test.cpp
    blender_test.cpp
    import_test.cpp
    jobs_test.cpp
  LINK_LIBS exclone::interchange nlohmann_json::nlohmann_json)
