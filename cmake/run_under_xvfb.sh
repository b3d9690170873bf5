#!/bin/sh
# Runs a command under a throwaway X server (xvfb-run -a). The search for a
# free display starts at a random number: several test processes (and other
# users of the machine) starting xvfb-run -a at once all probe :99 first and
# can end up on one server that vanishes when its owner exits.
start=$(( ( $$ * 7919 + $(date +%N | sed 's/^0*//;s/^$/0/') ) % 5000 + 100 ))
exec xvfb-run -a -n "$start" -s "-screen 0 1600x1200x24 -noreset" "$@"
