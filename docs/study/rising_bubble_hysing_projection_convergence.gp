set terminal pngcairo size 1400,650 font ',10' noenhanced
set output 'rising_bubble_hysing_projection_convergence.png'
set multiplot layout 1,2 title "rise vs particle spacing (2-core dev VM, 1 thread)\nmean rise 0.5-3 s: observed order 3.51, Richardson limit 0.2155\nlargest rise velocity: no observed order (differences -0.02246, +0.005805 not monotone and shrinking)\nheight at 3 s: observed order 2.63, Richardson limit 1.084 (+0.2% of the reference 1.081)"
set logscale x
set grid
set key bottom left
set xrange [*:*] reverse
set xlabel 'l0 [m] (log)'
set ylabel 'rise velocity [m/s]'
plot 'rising_bubble_hysing_projection_convergence.dat' using 1:2 with linespoints lw 2 pt 7 title 'mean over 0.5-3 s', \
     '' using 1:3 with linespoints lw 2 pt 5 title 'largest', \
     '' using 1:2:(sprintf('%.0f s', $5)) with labels font ',8' offset 0,1 notitle, 0.24170 with lines dt 2 lw 2 title 'reference largest'
set ylabel 'centroid height at 3 s [m]'
plot 'rising_bubble_hysing_projection_convergence.dat' using 1:4 with linespoints lw 2 pt 7 title 'MPS', 1.08130 with lines dt 2 lw 2 title 'reference'
unset multiplot
