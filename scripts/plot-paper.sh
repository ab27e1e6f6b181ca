#!/usr/bin/env bash
# Regenerates the paper's figures (Figs. 4-10 of Munasinghe et al. 2004) from the records of
# the three shipped experiments, run in lockstep by telerobot-sim.
#   scripts/plot-paper.sh [BUILD_DIR] [OUT_DIR]     (defaults: build, docs/figures)
# Needs gnuplot (Debian gnuplot-nox) and awk.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
out=${2:-docs/figures}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$out"
sim="$build/bin/telerobot-sim"

"$sim" config/experiments/paper-high.json --csv "$work/high.csv" > "$work/high.json"
"$sim" config/experiments/paper-low.json --rtt-ms 350 --csv "$work/low.csv" > "$work/low.json"
"$sim" config/experiments/paper-low-blend.json --rtt-ms 350 --csv "$work/blend.csv" > "$work/blend.json"

# Motion rows only (phase >= 1), time from the start of the motion, speed over a centred
# 20-cycle window (the encoder quantum would otherwise read as noise) and tracking error.
derive() {
  awk -F, 'NR > 1 && $3 >= 1 { n++; t[n] = $2; for (i = 4; i <= 15; i++) v[n, i] = $i }
    END {
      t0 = t[1]; w = 10
      for (k = 1; k <= n; k++) {
        sp = 0
        if (k > w && k + w <= n) {
          dx = v[k + w, 13] - v[k - w, 13]; dy = v[k + w, 14] - v[k - w, 14]; dz = v[k + w, 15] - v[k - w, 15]
          sp = sqrt(dx * dx + dy * dy + dz * dz) / (t[k + w] - t[k - w])
        }
        ex = v[k, 13] - v[k, 10]; ey = v[k, 14] - v[k, 11]; ez = v[k, 15] - v[k, 12]
        printf "%.3f", t[k] - t0
        for (i = 4; i <= 15; i++) printf " %.9f", v[k, i]
        printf " %.6f %.9f\n", sp, sqrt(ex * ex + ey * ey + ez * ez)
      }
    }' "$1"
}
for run in high low blend; do derive "$work/$run.csv" > "$work/$run.dat"; done
# Columns of the .dat files: 1 t, 2-4 q_ref, 5-7 q, 8-10 x_ref, 11-13 x, 14 speed, 15 error.

gnuplot <<GP
set terminal pngcairo size 1100,760 font "DejaVu Sans,11"
set grid
set key outside right
\$wp << EOD
0.227 0.034 0.360
0.318 0.067 0.255
0.280 -0.100 0.300
EOD

do for [run in "high low"] {
  set output sprintf("$out/fig-%s-joints-cartesian.png", run)
  set multiplot layout 2,1 title (run eq "high" ? "High-level supervisory control (Fig. 4)" : "Low-level supervisory control, move and wait, 350 ms RTT (Fig. 6)")
  set ylabel "joint angle [rad]"
  plot for [j=0:2] sprintf("$work/%s.dat", run) u 1:(column(2+j)) w l lw 2 dt 2 t sprintf("q%d ref", j+1), \
       for [j=0:2] sprintf("$work/%s.dat", run) u 1:(column(5+j)) w l lw 1 t sprintf("q%d", j+1)
  set ylabel "position [m]"
  set xlabel "time [s]"
  plot for [j=0:2] sprintf("$work/%s.dat", run) u 1:(column(8+j)) w l lw 2 dt 2 t sprintf("%s ref", word("x y z", j+1)), \
       for [j=0:2] sprintf("$work/%s.dat", run) u 1:(column(11+j)) w l lw 1 t word("x y z", j+1)
  unset multiplot
  unset xlabel

  set output sprintf("$out/fig-%s-path3d.png", run)
  set title (run eq "high" ? "End-effector path, high level (Fig. 5)" : "End-effector path, low level (Fig. 7)")
  set xlabel "x [m]"; set ylabel "y [m]"; set zlabel "z [m]"
  set view 60, 30
  set xyplane relative 0
  splot sprintf("$work/%s.dat", run) u 8:9:10 w l lw 3 dt 2 t "planned", \
        sprintf("$work/%s.dat", run) u 11:12:13 w l lw 1 t "measured", \
        \$wp u 1:2:3 w p pt 7 ps 1.5 t "waypoints"
  unset title; unset xlabel; unset ylabel; unset zlabel
}

set output "$out/fig-speed.png"
set title "End-effector speed (Fig. 8): high level, low level move-and-wait, low level blend"
set xlabel "time [s]"; set ylabel "speed [m/s]"
plot "$work/high.dat" u 1:14 w l lw 2 t "high, 0.03 m/s", \
     "$work/low.dat" u 1:14 w l lw 1 t "low, move and wait, 0.02 m/s", \
     "$work/blend.dat" u 1:14 w l lw 1 t "low, blend, 0.02 m/s"

set output "$out/fig-error.png"
set title "Tracking error of the end effector (Fig. 9)"
set ylabel "error [m]"; set format y "%.0e"
plot "$work/high.dat" u 1:15 w l t "high", "$work/low.dat" u 1:15 w l t "low, move and wait", "$work/blend.dat" u 1:15 w l t "low, blend"
set format y "% g"

set output "$out/fig-low-zoom.png"
set title "Incremental motion, a slice of the low-level run (Fig. 10)"
set xrange [5:8]
set multiplot layout 2,1
set ylabel "speed [m/s]"
plot "$work/low.dat" u 1:14 w l t "move and wait", "$work/blend.dat" u 1:14 w l t "blend"
set ylabel "x [m]"
plot "$work/low.dat" u 1:11 w l t "x, move and wait", "$work/blend.dat" u 1:11 w l t "x, blend"
unset multiplot
GP

for run in high low blend; do
  printf '%s: ' "$run"
  tr -d '\n ' < "$work/$run.json" | sed 's/,"simulated_time_s.*//'
  echo '}'
done
echo "figures written to $out"
