# Plots of the accuracy sweep (tests/full/accuracy_sweep.cpp):
#   build/bin/full_accuracy_sweep --target 0.01 --budget-s 30 --out docs/img/full_accuracy.csv
#   gnuplot -e "csv='docs/img/full_accuracy.csv'" docs/img/full_accuracy.gp
# Writes docs/img/full_rel_vs_pvc.png (fast vs full, 550 nm, per diameter and flake type, mean |rel| over
# the six geometries) and docs/img/full_check_implicit.png (fast vs implicit MC: the solver check).
if (!exists("csv")) csv = 'docs/img/full_accuracy.csv'
set datafile separator ','
set terminal pngcairo size 1000,420 font ',10'
set key bottom left
set logscale x
set xlabel 'flake pvc'
set grid

set output 'docs/img/full_rel_vs_pvc.png'
set multiplot layout 1,2
set ylabel '(fast - full) / full at 550 nm, %'
set yrange [-80:20]
set xrange [0.0007:0.3]
do for [type in "metallic pearl"] {
  set title type.' flakes, sigma 10 deg, layer 20 um'
  plot for [d in "5 15 50"] csv using (strcol(1) eq 'pvc-diameter' && strcol(2) eq type && $4 == d+0 && $8 == 550 && $7 == 15 ? $3 : 1/0):(100*$14):(100*$11/$10) with yerrorbars title 'D '.d.' um, as15', \
       for [d in "5 15 50"] csv using (strcol(1) eq 'pvc-diameter' && strcol(2) eq type && $4 == d+0 && $8 == 550 && $7 == 45 ? $3 : 1/0):(100*$14) with linespoints title 'D '.d.' um, as45'
}
unset multiplot

set output 'docs/img/full_check_implicit.png'
unset logscale x
set autoscale x
set yrange [-20:20]
set xlabel 'case (row)'
set ylabel '(fast - implicit MC) / implicit, %'
set title 'fast model vs implicit-flake Monte Carlo (same physics): every case, geometry and wavelength'
plot csv using 0:(100*$15):(300*$13/$12) with yerrorbars title '3 standard errors', 0.5 with lines lc 'grey' notitle, -0.5 with lines lc 'grey' notitle
