set terminal pngcairo size 1400,1300 font ',10' noenhanced
set output 'dambreak_study.png'
set multiplot layout 2,1 title "2D dam break, Martin & Moyce n^2 = 2: error vs stepping time (2-core Debian 12 VM (2 x 2.1 GHz), 2026-12-24, idle)"
set logscale x
set grid
set key top right
set xlabel 'stepping wall time to T = 3.3 [s] (log)'
set ylabel 'front RMS error |dZ| vs experiment'
plot 'dambreak_study_points.dat' using 1:2 with points pt 7 ps 1.2 title 'configurations', \
     '' using 1:2:4 with labels font ',7' offset 0,0.7 notitle, \
     'dambreak_study_pareto.dat' using 1:2 with linespoints lw 2 pt 6 ps 2 title 'Pareto front'
set ylabel 'front RMS error after the best time shift'
plot 'dambreak_study_points.dat' using 1:3 with points pt 7 ps 1.2 title 'configurations', \
     '' using 1:3:4 with labels font ',7' offset 0,0.7 notitle, \
     'dambreak_study_pareto_shifted.dat' using 1:2 with linespoints lw 2 pt 6 ps 2 title 'Pareto front'
unset multiplot
