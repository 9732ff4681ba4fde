set terminal pngcairo size 2000,650 font ',10' noenhanced
set output 'bubble_convergence.png'
set multiplot layout 1,3 title "rise vs particle spacing (mean of 6 runs a level, bars 2 standard errors)\nmean rise 0.06-0.18 s: no observed order (differences -0.004705, -0.006983 not monotone and shrinking)\nall gas's mean rise 0.06-0.18 s: no observed order (differences +0.008923 +- 0.0026, +0.0003233 +- 0.0018 (standard errors) not both beyond twice their standard error: within the ensemble's scatter)\nlargest rise velocity: no observed order (differences -0.002105 +- 0.0015, +0.00041 +- 0.0017 (standard errors) not both beyond twice their standard error: within the ensemble's scatter)\nheight at 0.2 s: no observed order (differences +0.002687 +- 0.001, -7.833e-05 +- 0.00021 (standard errors) not both beyond twice their standard error: within the ensemble's scatter)\ngas shed from the largest body 0.06-0.18 s: observed order 2.68, Richardson limit 0.05156 (it falls as l0^1.48 over the 4 levels)"
set logscale x
set grid
set key bottom left
set xrange [0.00125:0.0002828]
set xlabel 'l0 [m] (log)'
set ylabel 'rise velocity [m/s]'
plot 'bubble_convergence.dat' using 1:2:(2*$6) with yerrorlines lw 2 pt 7 lc 1 title 'mean over 0.06-0.18 s', \
     '' using 1:3:(2*$7) with yerrorlines lw 2 pt 5 lc 2 title 'largest', \
     '' using 1:9:(2*$10) with yerrorlines lw 2 pt 9 lc 3 title 'mean of all the gas over 0.06-0.18 s', \
     '' using 1:2:(sprintf('%.0f s', $5)) with labels font ',8' offset 0,1.5 notitle, 'bubble_convergence_members.dat' using 1:2 with points pt 6 ps 0.6 lc 1 title 'runs (Courant +-5 %)', '' using 1:3 with points pt 4 ps 0.6 lc 2 notitle, '' using 1:5 with points pt 8 ps 0.6 lc 3 notitle, 0.10803 with lines dt 2 lw 2 title 'Collins 0.52 sqrt(gR)'
set ylabel 'centroid height at 0.2 s [m]'
plot 'bubble_convergence.dat' using 1:4:(2*$8) with yerrorlines lw 2 pt 7 lc 1 title 'MPS', 'bubble_convergence_members.dat' using 1:4 with points pt 6 ps 0.6 lc 1 title 'runs'
set ylabel 'gas outside the largest body (1 - smallest share in it, 0.06-0.18 s)'
set yrange [0:*]
plot 'bubble_convergence.dat' using 1:11:(2*$12) with yerrorlines lw 2 pt 7 lc 1 title 'mean', 'bubble_convergence_members.dat' using 1:6 with points pt 6 ps 0.6 lc 1 title 'runs'
unset multiplot
