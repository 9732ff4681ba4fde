set terminal pngcairo size 2000,650 font ',10' noenhanced
set output 'bubble_nomura_convergence.png'
set multiplot layout 1,3 title "rise vs particle spacing (mean of 4 runs a level, bars 2 standard errors)\nmean rise 0.06-0.18 s: no observed order (differences +0.01268 +- 0.0094, -0.01252 +- 0.012 (standard errors) not both beyond twice their standard error: within the ensemble's scatter)\nall gas's mean rise 0.06-0.18 s: no observed order (differences +0.006809 +- 0.01, -0.0246 +- 0.015 (standard errors) not both beyond twice their standard error: within the ensemble's scatter)\nlargest rise velocity: no observed order (differences +0.009834 +- 0.0041, +0.003146 +- 0.007 (standard errors) not both beyond twice their standard error: within the ensemble's scatter)\nheight at 0.2 s: no observed order (differences -0.001463 +- 0.00075, -0.0002695 +- 0.0015 (standard errors) not both beyond twice their standard error: within the ensemble's scatter)\ngas shed from the largest body 0.06-0.18 s: no observed order (differences +0.08602 +- 0.027, +0.0756 +- 0.05 (standard errors) not both beyond twice their standard error: within the ensemble's scatter)"
set logscale x
set grid
set key bottom left
set xrange [0.00125:0.0004]
set xlabel 'l0 [m] (log)'
set ylabel 'rise velocity [m/s]'
plot 'bubble_nomura_convergence.dat' using 1:2:(2*$6) with yerrorlines lw 2 pt 7 lc 1 title 'mean over 0.06-0.18 s', \
     '' using 1:3:(2*$7) with yerrorlines lw 2 pt 5 lc 2 title 'largest', \
     '' using 1:9:(2*$10) with yerrorlines lw 2 pt 9 lc 3 title 'mean of all the gas over 0.06-0.18 s', \
     '' using 1:2:(sprintf('%.0f s', $5)) with labels font ',8' offset 0,1.5 notitle, 'bubble_nomura_convergence_members.dat' using 1:2 with points pt 6 ps 0.6 lc 1 title 'runs (Courant +-5 %)', '' using 1:3 with points pt 4 ps 0.6 lc 2 notitle, '' using 1:5 with points pt 8 ps 0.6 lc 3 notitle, 0.10803 with lines dt 2 lw 2 title 'Collins 0.52 sqrt(gR)'
set ylabel 'centroid height at 0.2 s [m]'
plot 'bubble_nomura_convergence.dat' using 1:4:(2*$8) with yerrorlines lw 2 pt 7 lc 1 title 'MPS', 'bubble_nomura_convergence_members.dat' using 1:4 with points pt 6 ps 0.6 lc 1 title 'runs'
set ylabel 'gas outside the largest body (1 - smallest share in it, 0.06-0.18 s)'
set yrange [0:*]
plot 'bubble_nomura_convergence.dat' using 1:11:(2*$12) with yerrorlines lw 2 pt 7 lc 1 title 'mean', 'bubble_nomura_convergence_members.dat' using 1:6 with points pt 6 ps 0.6 lc 1 title 'runs'
unset multiplot
