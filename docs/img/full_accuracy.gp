# Plots of the accuracy sweep (tests/full/accuracy_sweep.cpp):
#   build/bin/full_accuracy_sweep --target 0.01 --budget-s 30 --out docs/img/full_accuracy.csv
#   gnuplot -e "csv='docs/img/full_accuracy.csv'" docs/img/full_accuracy.gp
# Writes docs/img/full_rel_vs_pvc.png (fast vs full at aspecular 15°, 550 nm, per diameter and flake type:
# filled points the fast model with correlated paths, open ones every path independent, as before 2026-12-20) and
# docs/img/full_check_implicit.png (the fast model with independent paths vs the implicit MC: the solver
# check). Columns: those of full_accuracy_sweep (f_fast_independent in column 10).
if (!exists("csv")) csv = 'docs/img/full_accuracy.csv'
set datafile separator ','
set terminal pngcairo size 1000,420 font ',10'
set key bottom left
set logscale x
set xlabel 'flake pvc'
set grid

set output 'docs/img/full_rel_vs_pvc.png'
set multiplot layout 1,2
set ylabel '(fast - full) / full, aspecular 15 deg, 550 nm, %'
set yrange [-80:20]
set xrange [0.0007:0.3]
do for [type in "metallic pearl"] {
  set title type.' flakes, sigma 10 deg, layer 20 um'
  plot for [i=1:3] csv using (strcol(1) eq 'pvc-diameter' && strcol(2) eq type && $4 == word("5 15 50", i)+0 && $8 == 550 && $7 == 15 ? $3 : 1/0):(100*$15):(100*$12/$11) with yerrorbars lc i pt 7 title 'D '.word("5 15 50", i).' um, correlated', \
       for [i=1:3] csv using (strcol(1) eq 'pvc-diameter' && strcol(2) eq type && $4 == word("5 15 50", i)+0 && $8 == 550 && $7 == 15 ? $3 : 1/0):(100*($10-$11)/$11) with points lc i pt 6 ps 1.3 title 'D '.word("5 15 50", i).' um, independent'
}
unset multiplot

set output 'docs/img/full_check_implicit.png'
unset logscale x
set autoscale x
set yrange [-20:20]
set xlabel 'case (row)'
set ylabel '(fast - implicit MC) / implicit, %'
set title 'fast model (independent paths) vs implicit-flake Monte Carlo (same physics): every case, geometry and wavelength'
plot csv using 0:(100*$16):(300*$14/$13) with yerrorbars title '3 standard errors', 0.5 with lines lc 'grey' notitle, -0.5 with lines lc 'grey' notitle
