#!/bin/sh
# Runs a rendering test: directly when a display is already given ($DISPLAY,
# e.g. scripts/test runs ctest under one xvfb-run), else under a throwaway X
# server. The search for a free display starts at a random number: several
# test processes (and other users of the machine) starting `xvfb-run -a` at
# once all probe :99 first and can end up on one server that vanishes when
# its owner exits. -noreset: the server must not reset between clients.
if [ -n "${DISPLAY:-}" ]; then
  exec "$@"
fi
start=$(( ( $$ * 7919 + $(date +%N | sed 's/^0*//;s/^$/0/') ) % 5000 + 100 ))
exec xvfb-run -a -n "$start" -s "-screen 0 1600x1200x24 -noreset" "$@"
