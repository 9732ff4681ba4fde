set terminal pngcairo size 1400,1400 font ',10' noenhanced
set output 'bubble_study.png'
set multiplot layout 2,1 title "2D bubble (water/air): error vs stepping time\nrise diverged or dispersed: l0=1mm nomura2001 laplacian C=0.2\nstatic bubble diverged: l0=1mm nomura2001 laplacian C=0.2\nrise diverged or dispersed: l0=1mm csf_brackbill1992 laplacian C=0.2\nrise diverged or dispersed: l0=0.75mm nomura2001 laplacian C=0.2\nstatic bubble diverged: l0=0.75mm nomura2001 laplacian C=0.2"
set logscale x
set grid
set key top right
set xlabel 'stepping wall time of the rise to 0.2 s [s] (log)'
set ylabel 'rise velocity error vs Collins 0.52 sqrt(gR)'
plot 'bubble_study_rise.dat' using 1:2 with points pt 7 ps 1.2 title 'configurations', \
     '' using 1:2:3 with labels font ',7' offset 0,0.7 notitle, \
     'bubble_study_rise_pareto.dat' using 1:2 with linespoints lw 2 pt 6 ps 2 title 'Pareto front'
set xlabel 'stepping wall time of the static bubble to 0.1 s [s] (log)'
set ylabel 'Laplace jump error |dp - sigma/R| / (sigma/R)'
plot 'bubble_study_laplace.dat' using 1:2 with points pt 7 ps 1.2 title 'configurations', \
     '' using 1:2:3 with labels font ',7' offset 0,0.7 notitle, \
     'bubble_study_laplace_pareto.dat' using 1:2 with linespoints lw 2 pt 6 ps 2 title 'Pareto front'
unset multiplot
