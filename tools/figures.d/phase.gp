# Phase diagram: the final class of each run of a catalogue over (Omega, F),
# one panel per initial shape, the loop count beside each symbol, and the
# stability boundary Omega_c(F) of eq. dispersion; of one catalogue
# (phase.png) or of several side by side (contact-phase.png: the contact rule
# and the barrier). A final shape that is not a certified stable one (status
# rest, evolving, ...: docs/catalogue.md) sits on a grey square. Set by
# tools/figures: sets (words: the data <set>.dat of each catalogue), stitles
# (their names, quoted words), boundary (the data <boundary>.dat), panels,
# ptitles (quoted words), classes, source (the catalogues' names).
# Data: <set>.dat (panel omega force class_index class loops status
# uncertified), <boundary>.dat (F omega_c).
nsets = words(sets)
# one catalogue: its panels in a row; several: a column each and a row per
# initial shape, so that each row compares the catalogues on one shape
cols = nsets > 1 ? nsets : panels
rows = nsets > 1 ? panels : 1
cw = 600
ch = 560
kw = 370
load "panels.gp"
load "common.gp"
load "classes.gp"
nclasses = words(classes)
setfile(s) = data."/".word(sets, s).".dat"

# axes, classes in the key and the grey squares' entry over every catalogue
wmax = 0
fmax = 0
uncertified = 0
array seen[nclasses]
do for [c = 1:nclasses] { seen[c] = 0 }
set autoscale xy
do for [s = 1:nsets] {
    stats setfile(s) u 2:3 nooutput
    wmax = STATS_max_x > wmax ? STATS_max_x : wmax
    fmax = STATS_max_y > fmax ? STATS_max_y : fmax
    do for [c = 1:nclasses] {
        stats setfile(s) u ($4 == c ? 1 : 0) nooutput
        seen[c] = seen[c] || STATS_sum > 0
    }
    stats setfile(s) u 8 nooutput
    uncertified = uncertified || STATS_sum > 0
}
wmax = wmax * 1.08
fmax = fmax > 0 ? fmax * 1.15 : 100
grey = "#d0d0d0"

set multiplot title sprintf("Final class over (Ω, F): %s (numbers: loops%s)", source, \
    uncertified ? "; grey square: not a certified stable shape" : "") font ",14"
set xlabel "elastocapillary number Ω"
# the catalogue's unit of force: dimensionless, like Omega
set ylabel "end force F  [1]"
set xrange [0:wmax]
set yrange [-0.12 * fmax:fmax]
set tmargin 4
set lmargin 10
do for [s = 1:nsets] {
    f = setfile(s)
    do for [p = 1:panels] {
        col = nsets > 1 ? s : p
        row = nsets > 1 ? p : 1
        eval panel(col, row)
        # the key once, beside the top right panel
        if (col == cols && row == 1) {
            eval key_right
            set key vertical samplen 2 spacing 1.3
        } else {
            unset key
        }
        set title (nsets > 1 ? word(stitles, s).": " : "").word(ptitles, p)
        plot data."/".boundary.".dat" u 2:1 w l ls 9 lw 1.5 t "Ω_c(F), eq. dispersion", \
             f u ($1 == p && $8 == 1 ? $2 : NaN):3 w p pt 5 ps 4.2 lc rgb grey \
                 t (uncertified ? "not certified (rest/evolving)" : ""), \
             for [c = 1:nclasses] f u (seen[c] && $1 == p && $4 == c ? $2 : NaN):3 w p pt cpt[c] \
                 ps 2.4 lw 2 lc rgb ccol[c] t (seen[c] ? (c < nclasses ? word(classes, c) : "no final shape (diverged)") : ""), \
             f u ($1 == p ? $2 : NaN):3:($6 > 0 ? sprintf("%d", $6) : "") w labels offset 0, 1.6 \
                 font ",10" notitle
    }
}
unset multiplot
