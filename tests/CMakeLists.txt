add_library(exclone_test_support STATIC support/test_support.cpp support/shapes.cpp)
target_include_directories(exclone_test_support PUBLIC support)
target_link_libraries(exclone_test_support PUBLIC exclone::core GTest::gtest)
target_compile_features(exclone_test_support PUBLIC cxx_std_17)

add_subdirectory(core)
add_subdirectory(clone)
add_subdirectory(synth)
add_subdirectory(apps)
