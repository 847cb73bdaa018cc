# The long filaments' cascade from noise (docs/validation.md section 9): a
# straight filament seeded with noise at Omega = 3e4, 1e5, 3e5 (epsilon =
# 2e-3), against time in e-folds of the fastest linear rate sigma*: the
# wave's largest deviation from the chord (top) and its mean sine mode over
# k*/pi of eq. dispersion (bottom), the snapshots with folds drawn filled;
# time on a logarithmic axis, so that the linear stage (sigma* t < 10) shows.
# Data: first-folds-<Omega>.dat (sigma* t, amplitude/epsilon, mode/(k*/pi),
# folds, loops), written by tools/figures.
height = 900
load "common.gp"
array om[3] = ["3e4", "1e5", "3e5"]
array lab[3] = ["Ω = 3·10^4", "Ω = 10^5", "Ω = 3·10^5"]
set multiplot layout 2,1 title "Straight long filaments seeded with noise (ε = 2·10^{-3}, M = 2000)" font ",13"
set logscale xy
set xrange [0.5:1000]
set format x "10^{%L}"
set format y "10^{%L}"
set ylabel "largest deviation from the chord / ε"
set key bottom right
plot for [i = 1:3] sprintf("%s/first-folds-%s.dat", data, om[i]) u 1:2 w l ls i t lab[i], \
     1 w l ls 9 t "ε"
unset logscale y
set logscale x
set format y "%g"
set yrange [0:1.6]
set xlabel "σ* t  (e-folds of the fastest linear rate)"
set ylabel "mean sine mode / (k*/π)"
set key bottom left
plot for [i = 1:3] sprintf("%s/first-folds-%s.dat", data, om[i]) u 1:($2 > 0.05 ? $3 : NaN) w l ls i t lab[i], \
     for [i = 1:3] sprintf("%s/first-folds-%s.dat", data, om[i]) u 1:($4 > 0 ? $3 : NaN) w p ls i pt 7 ps 0.6 t "", \
     1 w l ls 9 t "k*/π of eq. dispersion"
unset multiplot
