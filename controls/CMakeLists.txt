# exclone::controls — the paper's §5 expression controls applied to dense
# animations: intensity knobs (global and per region), mixing of several
# animations or blendshape weight tracks, a zero-phase Butterworth low-pass
# for jitter, and time remapping. Depends on core only (Eigen), so the
# `minimal` preset always builds it; file readers for regions and landmarks
# (JSON) live in interchange/ and the CLI.
exclone_add_library(NAME controls
  SRCS
    src/intensity.cpp
    src/mixing.cpp
    src/temporal.cpp
  PUBLIC_LINK_LIBS exclone::core
)
