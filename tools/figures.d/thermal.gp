# A thermal ensemble (docs/sweep.md, configs/thermal-ensemble.json): the
# probability of each final class against kT, with its 95% Wilson score
# interval, over the replicas at each temperature of Fig. 5b's scene
# (Omega = 2500, F = 500). Data: thermal.dat (tools/figures), a block per
# class named in `names`.
width = 900
height = 620
load "common.gp"
set title sprintf("Final class against temperature, Ω = 2500, F = 500 (%s)", source) font ",13"
set xlabel "kT (B/L)"
set ylabel "probability (95% Wilson interval)"
set logscale x
set xrange [*:*]
set offsets graph 0.05, graph 0.05, 0, 0
set yrange [-0.02:1.02]
set key outside right
plot for [i = 1:words(names)] sprintf("%s/thermal.dat", data) index (i - 1) \
     u ($1 * (1 + 0.04 * (i - (words(names) + 1) / 2.0))):2:3:4 w yerrorlines lc i lw 2 pt 7 t word(names, i)
