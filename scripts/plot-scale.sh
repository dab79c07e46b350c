#!/usr/bin/env bash
# Draws docs/scale.png, query time against snapshots (log-log), from docs/scale.dat
# (measured with build/bench/s2m_bench_scale; README "Scale: corpus, cost and ANN").
# Needs gnuplot (apt-get install gnuplot-nox); nothing else runs this script.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
command -v gnuplot > /dev/null || { echo "error: gnuplot is not installed (apt-get install gnuplot-nox)" >&2; exit 1; }
gnuplot <<GP
set terminal pngcairo size 800,520 font ",11"
set output "$here/docs/scale.png"
set datafile missing "?"
set logscale xy
set grid
set key top left
set xlabel "snapshots"
set ylabel "ms per query (warm, top 10 clips)"
set title "Query time against database size (2 shared AMD EPYC cores, no GPU; see README)"
plot "$here/docs/scale.dat" using 1:2 with linespoints lw 2 title "cpu (exhaustive, AVX2, 2 threads)", \
     "" using 1:3 with linespoints lw 2 title "vulkan on lavapipe (exhaustive)", \
     "" using 1:4 with linespoints lw 2 title "ann (FLANN kd-tree, 1000 neighbours) + exact rescoring", \
     "" using 1:5 with linespoints lw 2 title "ann, 250 neighbours"
GP
echo "wrote $here/docs/scale.png"
