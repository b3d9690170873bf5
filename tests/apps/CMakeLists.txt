exclone_add_test(NAME apps
  SRCS
    capture_commands_test.cpp
    cli_test.cpp
    interchange_cli_test.cpp
    synth_head_cli_test.cpp
  LINK_LIBS exclone_cli)
