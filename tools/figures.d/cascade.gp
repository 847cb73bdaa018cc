# The cascade of a long filament to its certified end (docs/validation.md
# section 9): the hairpin of configs/long/hairpin-1e5-barrier.json (Omega =
# 1e5, epsilon = 2e-3, M = 2000, the barrier) from t = 0 to the end of its
# stability probe, on a logarithmic time axis. Top left: the energy and its
# bending part; top right: the folds of each generation and the loops;
# bottom: eight snapshots, each scaled to its own box (the bar is 0.05 L).
# The dashed line is the candidate rest t_rest the probe kicked and
# certified. Data: the stored docs/data/cascade-1e5-*.dat of tools/cascade
# (make cascade), passed as trace, classes, shapes.
width = 1600
height = 1000
load "common.gp"
t_rest = real(system(sprintf("sed -n 's/.*t_rest = \\([0-9.e+-]*\\).*/\\1/p' %s | head -1", classes)))
t_end = real(system(sprintf("tail -1 %s | cut -d' ' -f1", trace)))
set multiplot title "The cascade of a long filament to its certified end: the hairpin at Ω = 10^5, ε = 2·10^{-3}, M = 2000 (configs/long/hairpin-1e5-barrier.json)" font ",13"
set logscale x
set xrange [8e-9:t_end * 1.5]
set format x "10^{%L}"
set xlabel "t  (ζL^4/B)"
set arrow 1 from t_rest, graph 0 to t_rest, graph 1 nohead ls 9
set label 1 "t_{rest}: kicked, back" at t_rest, graph 0.93 right offset -0.5, 0
set size 0.5, 0.55
set origin 0, 0.42
set ylabel "energy (B/L)"
set y2label "bending energy (B/L)"
set y2tics
set key center right
plot trace u 1:2 w l ls 1 t "energy", \
     trace u 1:3 axes x1y2 w l ls 2 t "bending energy (right axis)"
unset y2tics
unset y2label
set origin 0.5, 0.42
set ylabel "count"
set yrange [0:*]
set key top left
plot classes u 1:4 w steps ls 1 t "folds, first generation", \
     classes u 1:5 w steps ls 2 t "folds of folds (second generation)", \
     classes u 1:3 w steps ls 3 t "loops", \
     classes u 1:2 w steps ls 9 t "all folds"
unset arrow 1
unset label 1
unset logscale x
unset xlabel
unset ylabel
set yrange [*:*]
set xrange [*:*]
unset key
unset grid
unset border
unset tics
set size ratio -1
array when[8]
do for [k = 0:7] {
    when[k + 1] = system(sprintf("awk '/^# snapshot/ { if (n++ == %d) { sub(/.*t = /, \"\"); print; exit } }' %s", k, shapes))
}
do for [k = 0:7] {
    set size 0.125, 0.4
    set origin k * 0.125, 0
    set title sprintf("t = %.3g", real(when[k + 1])) font ",11"
    stats shapes index k u 1:2 nooutput
    x0 = STATS_min_x
    y0 = STATS_min_y
    set arrow 2 from x0, y0 - 0.01 to x0 + 0.05, y0 - 0.01 nohead lw 2
    plot shapes index k u 1:2 w l ls 1 lw 1.2
    unset arrow 2
}
unset multiplot
