set terminal pngcairo size 1500,2000 font ',10' noenhanced
set output 'surface_study.png'
set multiplot layout 3,1 title "Surfaces: quality vs time to surface a 100k-particle column (2 threads, load average 1.49 -> 2.00); labels on the fronts' points, all points named in surface_study.csv"
set logscale xy
set grid
set key top right
set xlabel 'seconds per million particles (log)'
set ylabel 'ball (12 l0) volume error [%] (log)'
plot 'surface_study_levelset.dat' using 1:2 with points pt 7 ps 1.3 lc rgb '#1f77b4' title 'levelset', \
     '' using 1:2:7 with labels font ',7' offset 0,0.8 tc rgb '#1f77b4' notitle, \
     'surface_study_levelset_front_volume.dat' using 1:2 with lines lw 2 lc rgb '#1f77b4' title 'levelset front', \
     'surface_study_mc.dat' using 1:2 with points pt 5 ps 1.3 lc rgb '#d62728' title 'mc', \
     '' using 1:2:7 with labels font ',7' offset 0,-0.8 tc rgb '#d62728' notitle, \
     'surface_study_mc_front_volume.dat' using 1:2 with lines lw 2 lc rgb '#d62728' title 'mc front'
set ylabel 'flat top: range and alignment spread [l0] (log)'
plot 'surface_study_levelset.dat' using 1:3 with points pt 7 ps 1.3 lc rgb '#1f77b4' title 'levelset flatness', \
     '' using 1:4 with points pt 6 ps 1.5 lc rgb '#1f77b4' title 'levelset alignment spread', \
     '' using 1:(($3>$4)?$3:$4):8 with labels font ',7' offset 0,0.8 tc rgb '#1f77b4' notitle, \
     'surface_study_levelset_front_flat.dat' using 1:2 with lines lw 2 lc rgb '#1f77b4' title 'levelset front (max of both)', \
     'surface_study_mc.dat' using 1:3 with points pt 5 ps 1.3 lc rgb '#d62728' title 'mc flatness', \
     '' using 1:4 with points pt 4 ps 1.5 lc rgb '#d62728' title 'mc alignment spread', \
     '' using 1:(($3>$4)?$3:$4):8 with labels font ',7' offset 0,-0.8 tc rgb '#d62728' notitle, \
     'surface_study_mc_front_flat.dat' using 1:2 with lines lw 2 lc rgb '#d62728' title 'mc front (max of both)'
set ylabel '3D dam break: max |V/V0 - 1| over frames [%] (log)'
plot 'surface_study_levelset.dat' using 1:($6>0?$6:1/0) with points pt 7 ps 1.3 lc rgb '#1f77b4' title 'levelset', \
     '' using 1:($6>0?$6:1/0):9 with labels font ',7' offset 0,0.8 tc rgb '#1f77b4' notitle, \
     'surface_study_mc.dat' using 1:($6>0?$6:1/0) with points pt 5 ps 1.3 lc rgb '#d62728' title 'mc', \
     '' using 1:($6>0?$6:1/0):9 with labels font ',7' offset 0,-0.8 tc rgb '#d62728' notitle
unset multiplot
