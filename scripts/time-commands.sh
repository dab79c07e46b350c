#!/usr/bin/env bash
# Times whole processes of sketch2mocap (start-up, mapping, checks, the work, exit): the
# median, fastest and slowest of N runs of each command, in milliseconds, the way a user
# meets them (docs/speed-and-scale.md).
#
#   scripts/time-commands.sh [-n RUNS] [--app BIN] [--db DB] [--mocap DIR] [--no-index]
#
# Without --db it indexes every frame of the CMU collection (--mocap, default
# ../shared/mocap/cmu: `index --resample time --snapshot-rate 120`, about 155,000
# snapshots) into a temporary folder, timing that too (frames per second with the file
# written). Runs are sequential; nothing else of ours runs meanwhile. The machine's load
# is printed before and after, since a shared machine's noise is part of any figure.
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
runs=11
app="$root/build/app/sketch2mocap"
db=""
mocap="${S2M_SHARED_MOCAP:-$root/../shared/mocap}/cmu"
index=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    -n) runs="$2"; shift 2 ;;
    --app) app="$2"; shift 2 ;;
    --db) db="$2"; shift 2 ;;
    --mocap) mocap="$2"; shift 2 ;;
    --no-index) index=0; shift ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) echo "time-commands.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
[[ -x "$app" ]] || { echo "time-commands.sh: no program at $app (build first)" >&2; exit 1; }
sketch="$root/data/sketches/walk.json"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

# The CPU ms (user + system) between two outputs of the `times` builtin (its second line:
# the children's user and system time, "0m1.234s 0m0.567s"). `times` itself must run in
# this shell, not in a $(...) subshell, so it writes to files.
cpu_between() {
  awk 'FNR == 2 { n = split($0, f, /[ms ]+/); t = (f[1] * 60 + f[2] + f[3] * 60 + f[4]) * 1000;
                  if (FILENAME == ARGV[1]) a = t; else b = t }
       END { printf "%.3f", b - a }' "$1" "$2"
}

# time_runs LABEL CMD...: runs CMD `runs` times (output discarded, failure fatal) and
# prints "LABEL wall-median wall-min wall-max cpu-median" in milliseconds, wall clock and
# CPU time (user + system, all threads): on a shared machine the wall clock includes
# waiting for a core, the CPU time does not. The wall median is left in $median_ms.
median_ms=0
time_runs() {
  local label="$1"; shift
  local walls=() cpus=() start end
  for ((i = 0; i < runs; ++i)); do
    times > "$tmp/times0"
    start=$EPOCHREALTIME
    "$@" > /dev/null 2> "$tmp/stderr" || { echo "time-commands.sh: failed: $*" >&2; cat "$tmp/stderr" >&2; exit 1; }
    end=$EPOCHREALTIME
    times > "$tmp/times1"
    walls+=("$(awk -v s="$start" -v e="$end" 'BEGIN { printf "%.3f", (e - s) * 1000 }')")
    cpus+=("$(cpu_between "$tmp/times0" "$tmp/times1")")
  done
  local sorted cpu
  sorted="$(printf '%s\n' "${walls[@]}" | sort -g)"
  cpu="$(printf '%s\n' "${cpus[@]}" | sort -g | sed -n "$(( (runs + 1) / 2 ))p")"
  median_ms="$(echo "$sorted" | sed -n "$(( (runs + 1) / 2 ))p")"
  printf '%-44s %9.1f %9.1f %9.1f %9.1f\n' "$label" "$median_ms" "$(echo "$sorted" | head -1)" "$(echo "$sorted" | tail -1)" "$cpu"
}

echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores; load before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "program: $app; $runs runs each"
printf '%-44s %9s %9s %9s %9s\n' "command" "median ms" "min ms" "max ms" "CPU ms"
if [[ -z "$db" ]]; then
  [[ -d "$mocap" ]] || { echo "time-commands.sh: no --db and no collection at $mocap" >&2; exit 1; }
  db="$tmp/all-frames.s2m"
  "$app" index "$mocap" -o "$db" --resample time --snapshot-rate 120 -q > /dev/null
fi
if [[ $index == 1 && -d "$mocap" ]]; then
  frames="$("$app" info "$db" --json | sed -n 's/^  "frame_count": \([0-9]*\),*$/\1/p')"
  time_runs "index $(basename "$mocap") (every frame, file written)" \
    "$app" index "$mocap" -o "$tmp/index-run.s2m" --resample time --snapshot-rate 120 -q
  printf '%-44s %9.0f frames/s (%s frames, median run)\n' "" "$(awk -v f="$frames" -v m="$median_ms" 'BEGIN { print f / m * 1000 }')" "$frames"
fi
time_runs "--version" "$app" --version
time_runs "info DB" "$app" info "$db"
time_runs "query DB walk.json --backend cpu" "$app" query "$db" "$sketch" --backend cpu
snapshots="$("$app" info "$db" --json | sed -n 's/^  "snapshot_count": \([0-9]*\),*$/\1/p')"
echo "database: $db, $snapshots snapshots, $(stat -c %s "$db") bytes"
echo "libraries loaded by --version: $(LD_DEBUG=files "$app" --version 2>&1 | grep -c 'calling init:')"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
