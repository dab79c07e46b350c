#!/usr/bin/env bash
# A synthetic scale corpus for measuring cost, memory and ANN recall (not accuracy):
#   scripts/make-scale-corpus.sh FACTOR OUT_DIR [extra augment flags, e.g. --ann]
# indexes every frame of ../shared/mocap (--resample time at 120 poses/s: 154,635
# snapshots) into OUT_DIR/base.db once, then writes OUT_DIR/scale-FACTOR.db holding
# FACTOR copies of every clip (`sketch2mocap augment`: mirrored, time-warped, on other
# subjects' bone lengths, with 1 degree of joint noise), about FACTOR x 155k snapshots:
# 7 gives ~10^6, 65 ~10^7 (about 6 GB on disk; check free disk and memory first).
# OUT_DIR must be outside the repository: the data is derived from ../shared/mocap.
set -euo pipefail
if [[ $# -lt 2 ]]; then
  echo "usage: $0 FACTOR OUT_DIR [augment flags...]" >&2
  exit 2
fi
factor=$1
out=$2
shift 2
here=$(cd "$(dirname "$0")/.." && pwd)
bin=${S2M_BIN:-$here/build/app/sketch2mocap}
mocap=${S2M_SHARED_MOCAP:-$here/../shared/mocap}
[[ -x $bin ]] || { echo "error: $bin not built (cmake --build build)" >&2; exit 1; }
[[ -d $mocap ]] || { echo "error: $mocap not found (set S2M_SHARED_MOCAP)" >&2; exit 1; }
mkdir -p "$out"
case "$(cd "$out" && pwd)/" in
  "$here"/*) echo "error: $out is inside the repository; generated data never goes there" >&2; exit 1 ;;
esac
if [[ ! -f $out/base.db ]]; then
  "$bin" index "$mocap" -o "$out/base.db" --resample time --snapshot-rate 120 -q
fi
"$bin" augment "$out/base.db" --factor "$factor" -o "$out/scale-$factor.db" "$@"
