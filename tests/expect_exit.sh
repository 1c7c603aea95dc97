#!/usr/bin/env bash
# expect_exit.sh CODE REGEX COMMAND...: passes only when COMMAND exits with CODE and its
# output (stdout and stderr) matches the extended REGEX. Unlike CTest's WILL_FAIL, a crash
# (a signal, exit 128+N) or the wrong failure does not count as the expected one.
set -u
want=$1 regex=$2
shift 2
out=$("$@" 2>&1)
got=$?
printf '%s\n' "$out"
if [ "$got" -ne "$want" ]; then
  echo "expect_exit: exit status $got, expected $want" >&2
  exit 1
fi
if ! printf '%s\n' "$out" | grep -Eq -- "$regex"; then
  echo "expect_exit: output does not match: $regex" >&2
  exit 1
fi
