#!/usr/bin/env bash
# Draws docs/scale.png, query time against snapshots (log-log), from docs/scale.dat
# (measured with build/bench/s2m_bench_scale; docs/speed-and-scale.md).
# Needs gnuplot (apt-get install gnuplot-nox); nothing else runs this script.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
command -v gnuplot > /dev/null || { echo "error: gnuplot is not installed (apt-get install gnuplot-nox)" >&2; exit 1; }
gnuplot <<GP
set terminal pngcairo size 860,600 font ",11" noenhanced
set output "$here/docs/scale.png"
set datafile missing "?"
set logscale xy
set grid
set key outside below font ",9" maxrows 4
set xlabel "snapshots"
set ylabel "ms per query (top 10 clips)"
set title "Query time against database size (2 AMD EPYC cores, no GPU; docs/speed-and-scale.md)"
plot "$here/docs/scale.dat" using 1:2 with linespoints lw 2 title "cpu, warm, exact (bounds, AVX2, 2 threads)", \\
     "" using 1:3 with linespoints lw 1 dt 2 title "cpu, warm, exact, before the bound's pass was rebuilt", \\
     "" using 1:4 with linespoints lw 2 title "cpu, one-shot process (map, check, lay out, search)", \\
     "" using 1:5 with linespoints lw 1 dt 2 title "cpu, one-shot process, before", \\
     "" using 1:6 with linespoints lw 2 title "cpu, every snapshot searched (score_all)", \\
     "" using 1:7 with linespoints lw 2 title "vulkan on lavapipe, warm", \\
     "" using 1:8 with linespoints lw 2 title "ann, 1000 neighbours + exact rescoring (recall 0.93 / 0.76)", \\
     "" using 1:9 with linespoints lw 2 title "ann, 250 neighbours (recall 0.86 / 0.70)"
GP
echo "wrote $here/docs/scale.png"
