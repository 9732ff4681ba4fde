set terminal pngcairo size 1400,600 font ',10' noenhanced
set output 'bubble_oscillation.png'
set multiplot layout 1,2 title "mode-2 drop period vs Lamb with rho_in + rho_out (R/l0 = 8, csf_brackbill1992)\nopen points: fit residual >= 0.15 (not a clean oscillation); diverged runs and fits pinned at the window's edge are not drawn"
set grid
set key top right
set logscale x
set xrange [0.5:2000]
set xlabel 'density ratio rho_in / rho_out (log)'
set ylabel 'period error [%]'
plot 'bubble_oscillation_laplacian.dat' using 1:($5 == 7 ? $2 : 1/0) with linespoints pt 7 ps 1.3 lw 2 lc 1 title "MPS Laplacian PPE", 'bubble_oscillation_laplacian.dat' using 1:($5 == 6 ? $2 : 1/0) with points pt 6 ps 1.6 lc 1 notitle, 'bubble_oscillation_scene.dat' using 1:($5 == 7 ? $2 : 1/0) with linespoints pt 7 ps 1.3 lw 2 lc 2 title "the bubble scene's solver", 'bubble_oscillation_scene.dat' using 1:($5 == 6 ? $2 : 1/0) with points pt 6 ps 1.6 lc 2 notitle, 0 with lines lc 0 notitle
set xlabel 'stepping time [s] (log)'
set xrange [*:*]
plot 'bubble_oscillation_laplacian.dat' using 3:($5 == 7 ? $2 : 1/0) with points pt 7 ps 1.3 lw 2 lc 1 title "MPS Laplacian PPE", 'bubble_oscillation_laplacian.dat' using 3:($5 == 6 ? $2 : 1/0) with points pt 6 ps 1.6 lc 1 notitle, 'bubble_oscillation_scene.dat' using 3:($5 == 7 ? $2 : 1/0) with points pt 7 ps 1.3 lw 2 lc 2 title "the bubble scene's solver", 'bubble_oscillation_scene.dat' using 3:($5 == 6 ? $2 : 1/0) with points pt 6 ps 1.6 lc 2 notitle, 0 with lines lc 0 notitle
unset multiplot
