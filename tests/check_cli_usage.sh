#!/usr/bin/env bash
# The vebs program's usage texts and option tables agree (programs/vebs/cli_options.h): for every
# command that `vebs --help` lists, --help and -h anywhere among its arguments print "usage: vebs
# <command>" to stdout and exit 0; every option its usage names is one it parses (given without its
# value it is a usage error about the value, exit 2, never an unknown option); and an option it does
# not have is an unknown option, exit 2, with the usage's command named in the message. --threads is
# one option (programs/vebs/cli_shared_options.h): every command that computes (all but info and view)
# takes it, with the same help line and so the same default.
set -euo pipefail
src=$1 build=$2
cli=${VEBS_CLI:-$build/vebs}
work=$build/check_cli_usage
rm -rf "$work"; mkdir -p "$work"
fail() { echo "FAIL: $*"; exit 1; }

commands=$("$cli" --help | awk '/^commands:/ { on = 1; next } on && NF == 0 { exit } on { print $1 }')
[ "$(echo "$commands" | wc -w)" -ge 9 ] || fail "vebs --help lists the commands: '$commands'"
checked=0
for command in $commands; do
  for help in "--help" "-h" "--no-such-option --help" "x -h"; do
    # shellcheck disable=SC2086 # the arguments are words on purpose
    "$cli" "$command" $help > "$work/out" 2> "$work/err" || fail "vebs $command $help exits $?"
    grep -q "^usage: vebs $command" "$work/out" || fail "vebs $command $help prints no usage"
    [ ! -s "$work/err" ] || fail "vebs $command $help writes to stderr: $(cat "$work/err")"
  done
  "$cli" "$command" --help > "$work/$command.usage"
  # Every option the usage names, in the synopsis, the option lines or the notes.
  options=$(grep -oE '(^|[^[:alnum:]-])(--[a-z][a-z-]*|-o)\b' "$work/$command.usage" | grep -oE -- '--?[a-z][a-z-]*' |
            grep -vx -- '--help' | sort -u || true)
  [ -n "$options" ] || [ "$command" = info ] || fail "vebs $command --help names no option"
  for option in $options; do
    status=0
    "$cli" "$command" "$option" > /dev/null 2> "$work/err" || status=$?
    [ "$status" -eq 2 ] || fail "vebs $command $option (no value) exits $status, not 2: $(cat "$work/err")"
    grep -q "^vebs $command: " "$work/err" || fail "vebs $command $option: the message names no command: $(cat "$work/err")"
    ! grep -qiE 'unknown (option|argument)|unexpected argument' "$work/err" ||
      fail "vebs $command --help names $option, which vebs $command does not take: $(cat "$work/err")"
    # A flag (its usage line gives it no value) is complete alone: the message is about what else is missing.
    grep -q -- "${option}" "$work/err" || grep -qE -- "^  ${option}  " "$work/$command.usage" ||
      fail "vebs $command $option: the message does not name the option: $(cat "$work/err")"
    checked=$((checked + 1))
  done
  status=0
  "$cli" "$command" --no-such-option > /dev/null 2> "$work/err" || status=$?
  [ "$status" -eq 2 ] || fail "vebs $command --no-such-option exits $status, not 2"
  grep -qE "^vebs $command: unknown (option|argument) '?--no-such-option" "$work/err" ||
    fail "vebs $command --no-such-option: $(cat "$work/err")"
done
threads_help=""
for command in $commands; do
  case $command in info | view) continue ;; esac
  line=$(grep -E -- '^ +--threads N ' "$work/$command.usage" | sed -E 's/^ +--threads N +//') ||
    fail "vebs $command --help lists no --threads N"
  [ -z "$threads_help" ] || [ "$line" = "$threads_help" ] ||
    fail "vebs $command --threads: '$line', another command: '$threads_help'"
  threads_help=$line
done
echo "$(echo "$commands" | wc -w) commands: --help and -h anywhere print the usage; the $checked options their usages name all parse; --threads: $threads_help"
