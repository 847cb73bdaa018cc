# Fig. 3a: sigma(k) of eq. dispersion at F = 200 below, at and above Omega_c.
# Set by tools/figures: omega_c (the computed critical value at F = 200).
load "common.gp"
set title sprintf("Fig. 3a: growth rate at F = 200, eq. dispersion (Ω_c = %.2f)", omega_c)
set xlabel "wavenumber k"
set ylabel "growth rate σ / 10^3"
set xrange [0:22]
set yrange [-25:15]
set key bottom left
file(w) = sprintf("%s/fig3a-W%d.dat", data, w)
plot 0 notitle ls 9, \
     file(900)  u 1:($2/1e3) w l ls 1 t "Ω = 900 (stable)", \
     file(1138) u 1:($2/1e3) w l ls 3 t "Ω = 1138 ≈ Ω_c (marginal)", \
     file(1400) u 1:($2/1e3) w l ls 2 t "Ω = 1400 (unstable)"
