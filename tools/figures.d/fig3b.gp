# Fig. 3b: critical Omega against the end force F.
load "common.gp"
set title "Fig. 3b: critical elastocapillary number Ω_c(F)"
set xlabel "end force F"
set ylabel "Ω_c"
set xrange [0:1000]
set yrange [0:*]
set key top left
plot data."/fig3b-analytic.dat" u 1:2 w l ls 1 t "eq. dispersion, min over k > 0", \
     data."/fig3b-grid.dat"     u 1:2 w l ls 3 dt 2 t "eq. dispersion, min over k = nπ", \
     data."/fig3b-grid.dat"     u 1:4 w l ls 2 dt 3 t "exact linear rate, min over k = nπ", \
     data."/fig3b-numeric.dat"  u 1:(($2 + $3) / 2) w p ls 2 t "protocol (M = 2000, Δt = 10^{-9}), bisection"
