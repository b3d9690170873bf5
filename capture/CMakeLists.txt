# exclone::capture — marker recordings: C3D, TRC and CSV readers/writers,
# format dispatch and gap filling. Depends on core only.
exclone_add_library(NAME capture
  SRCS
    src/c3d_parameters.cpp
    src/c3d_reader.cpp
    src/c3d_writer.cpp
    src/csv.cpp
    src/gap_filling.cpp
    src/recording_io.cpp
    src/text_util.cpp
    src/trc.cpp
  PUBLIC_LINK_LIBS exclone::core
)
