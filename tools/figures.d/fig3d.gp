# Fig. 3d: the band of unstable k of eq. dispersion against Omega at F = 0,
# with k* and the large-k estimates k* ~ sqrt(Omega - 2F)/2, k_max ~ sqrt(2) k*.
load "common.gp"
set title "Fig. 3d: unstable band of eq. dispersion, F = 0"
set xlabel "elastocapillary number Ω"
set ylabel "wavenumber k"
set xrange [0:5000]
set yrange [0:55]
set key top left
set arrow 1 from 144, 0 to 144, 55 nohead lc rgb "#555555" dt 3
set label 1 "Ω_c = 144" at 180, 3 front
f = data."/fig3d.dat"
plot f u 1:2:3 w filledcurves fc rgb "#9ecae1" fs solid 0.7 t "unstable band σ(k) > 0", \
     f u 1:4 w l ls 1 t "most unstable mode k*", \
     f u 1:5 w l ls 1 dt 2 t "estimate k* ≈ √(Ω-2F)/2", \
     f u 1:6 w l ls 2 dt 2 t "estimate k_{max} ≈ √2 k*", \
     f u 1:3 w l lc rgb "#2171b5" lw 1 t "band edge k_{hi}"
