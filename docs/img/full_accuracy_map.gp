# The map of where the fast model is within 2 %, 5 %, 10 % of the full model (docs/model-accuracy.md §4):
#   python3 docs/img/full_accuracy_map.py docs/img/full_accuracy.csv docs/img/full_accuracy_long_*.csv  # writes docs/img/full_accuracy.csv.map.dat
#   gnuplot -e "dat='docs/img/full_accuracy.csv.map.dat'" docs/img/full_accuracy_map.gp
# One panel per flake type (columns) and view (rows: the mean and the worst |fast - full| / full over the six
# ASTM geometries and 450/550/650 nm): pvc (x, log) by diameter (y, log); the colour is the class (shown
# within 2, 5, 10 % at 2 standard errors of the full model, unresolved, or shown outside 10 %), the label
# the value in %. The classes are defined in docs/img/full_accuracy_map.py.
if (!exists("dat")) dat = 'docs/img/full_accuracy.csv.map.dat'
set terminal pngcairo size 1250,840 font ',10'
set output 'docs/img/full_accuracy_map.png'
set logscale xy
set xrange [0.0006:0.35]
set yrange [3.5:70]
set xlabel 'flake pvc'
set ylabel 'flake diameter (um)'
set xtics (0.001, 0.005, 0.02, 0.05, 0.1, 0.2)
set ytics (5, 15, 50)
set cbrange [-0.5:4.5]
set palette defined (0 '#1a9850', 1 '#91cf60', 2 '#d9ef8b', 3 '#bdbdbd', 4 '#d73027')
set palette maxcolors 5
set cbtics ('within 2%%' 0, 'within 5%%' 1, 'within 10%%' 2, 'unresolved' 3, 'outside 10%%' 4)
set key off
set multiplot layout 2,2
do for [view in "mean worst"] {
  col = view eq 'mean' ? 4 : 6
  do for [type in "metallic pearl"] {
    if (type eq 'metallic') { unset colorbox; set rmargin 4 } else { set colorbox; set rmargin 16 }
    set title type.' flakes: '.view.' of 6 geometries x 3 wavelengths'
    plot dat using (strcol(1) eq type ? $2 : 1/0):3:col with points pt 5 ps 6 palette, \
         dat using (strcol(1) eq type ? $2 : 1/0):3:(sprintf('%.0f', column(col + 1))) with labels font ',9'
  }
}
unset multiplot
