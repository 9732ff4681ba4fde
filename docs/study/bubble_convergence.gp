set terminal pngcairo size 1400,650 font ',10' noenhanced
set output 'bubble_convergence.png'
set multiplot layout 1,2 title "rise vs particle spacing (2-core Debian 12 VM, 1 thread, 2026-12-23)\nmean rise 0.06-0.18 s: no observed order (differences -0.003255, -0.007775 not monotone and shrinking)\nlargest rise velocity: plateau (fitted order 13.8 is not an asymptotic order), limit 0.135\nheight at 0.2 s: plateau (fitted order 7.2 is not an asymptotic order), limit 0.02806"
set logscale x
set grid
set key bottom left
set xrange [*:*] reverse
set xlabel 'l0 [m] (log)'
set ylabel 'rise velocity [m/s]'
plot 'bubble_convergence.dat' using 1:2 with linespoints lw 2 pt 7 title 'mean over 0.06-0.18 s', \
     '' using 1:3 with linespoints lw 2 pt 5 title 'largest', \
     '' using 1:2:(sprintf('%.0f s', $5)) with labels font ',8' offset 0,1 notitle, 0.10803 with lines dt 2 lw 2 title 'Collins 0.52 sqrt(gR)'
set ylabel 'centroid height at 0.2 s [m]'
plot 'bubble_convergence.dat' using 1:4 with linespoints lw 2 pt 7 title 'MPS'
unset multiplot
