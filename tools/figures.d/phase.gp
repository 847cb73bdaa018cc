# Phase diagram: the final class of each run of a catalogue over (Omega, F),
# one panel per initial shape, the loop count beside each symbol, and the
# stability boundary Omega_c(F) of eq. dispersion. A final shape that is not a
# certified stable one (status rest, evolving, ...: docs/catalogue.md) sits on
# a grey square. Set by tools/figures: panels, ptitles (quoted words),
# classes, source (the catalogue's name). Data: phase.dat (panel omega force
# class_index class loops status uncertified), phase-omega-c.dat (F omega_c).
height = 560
width = 600 * panels + 260
load "common.gp"
load "classes.gp"
f = data."/phase.dat"
nclasses = words(classes)

set autoscale xy
stats f u 2:3 nooutput
wmax = STATS_max_x * 1.08
fmax = STATS_max_y > 0 ? STATS_max_y * 1.15 : 100
array seen[nclasses]
do for [c = 1:nclasses] {
    stats f u ($4 == c ? 1 : 0) nooutput
    seen[c] = STATS_sum > 0
}
stats f u 8 nooutput
uncertified = STATS_sum > 0
grey = "#d0d0d0"

set multiplot title sprintf("Final class over (Ω, F): %s (numbers: loops%s)", source, \
    uncertified ? "; grey square: not a certified stable shape" : "") font ",14"
set xlabel "elastocapillary number Ω"
# the catalogue's unit of force: dimensionless, like Omega
set ylabel "end force F  [1]"
set xrange [0:wmax]
set yrange [-0.12 * fmax:fmax]
set tmargin 4
# the key once, right of the last panel, which is wider by its width
set lmargin 10
do for [p = 1:panels] {
    if (p < panels) {
        unset key
        set size 600.0 / width, 1
    } else {
        set key outside right top vertical samplen 2 spacing 1.3
        set size 860.0 / width, 1
    }
    set origin (p - 1) * 600.0 / width, 0
    set title word(ptitles, p)
    plot data."/phase-omega-c.dat" u 2:1 w l ls 9 lw 1.5 t "Ω_c(F), eq. dispersion", \
         f u ($1 == p && $8 == 1 ? $2 : NaN):3 w p pt 5 ps 4.2 lc rgb grey \
             t (uncertified ? "not certified (rest/evolving)" : ""), \
         for [c = 1:nclasses] f u (seen[c] && $1 == p && $4 == c ? $2 : NaN):3 w p pt cpt[c] \
             ps 2.4 lw 2 lc rgb ccol[c] t (seen[c] ? (c < nclasses ? word(classes, c) : "no final shape (diverged)") : ""), \
         f u ($1 == p ? $2 : NaN):3:($6 > 0 ? sprintf("%d", $6) : "") w labels offset 0, 1.6 \
             font ",10" notitle
}
unset multiplot
