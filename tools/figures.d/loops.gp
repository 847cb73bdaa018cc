# Loop count of the final shape against Omega, one colour per end force F and
# one symbol per series, beside k*/pi of eq. dispersion at the same F (the
# number of half-wavelengths of the fastest mode along the filament): in one
# panel (loops.png: a series per initial shape) or in several stacked on one
# Omega axis (contact-loops.png: a panel per initial shape, a series per
# near-contact model). A final shape that is not a certified stable one
# (status rest, evolving, ...: docs/catalogue.md) sits on a grey square, as in
# phase.png. Set by tools/figures: name (the data), panels, ptitles and
# stitles (the panels' and the series' names, quoted words), series, spt (the
# series' point types, words), forces (words), source.
# Data: <name>.dat (panel series omega force loops class uncertified),
# <name>-kstar-F<F>.dat (omega k_star/pi).
cols = 1
rows = panels
cw = 950
ch = panels > 1 ? 450 : 650
kw = 450  # the key beside the plot: inside it hid the k*/pi curves
load "panels.gp"
load "common.gp"
array fcol[6] = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"]
nf = words(forces)
f = data."/".name.".dat"
kstar(i) = sprintf("%s/%s-kstar-F%s.dat", data, name, word(forces, i))

# one Omega and loop axis for every panel, so that the panels compare
set autoscale xy
stats f u 3 nooutput
set xrange [0:STATS_max * 1.04]
stats f u 5 nooutput
ymax = STATS_max
do for [i = 1:nf] {
    # empty where this F is stable at every Omega of the grid (stats then
    # leaves STATS_max undefined)
    stats kstar(i) u 2 nooutput
    if (exists("STATS_max")) { ymax = STATS_max > ymax ? STATS_max : ymax }
}
set yrange [0:ceil(ymax * 1.05)]
stats f u 7 nooutput
uncertified = STATS_sum > 0

# the symbols of each (F, series) are shifted a little in Omega so that equal
# counts do not hide each other
n = nf * series
shift(i, s) = ((i - 1) * series + s - (n + 1) / 2.0) * 30

set multiplot title sprintf("Loops of the final shape against Ω (%s), and k*/π of eq. dispersion", source) \
    font ",14"
set xlabel sprintf("elastocapillary number Ω  (symbols of one Ω spread over ±%.0f)", (n - 1) / 2.0 * 30)
set ylabel "loops of the final shape;  k*/π"
set tmargin 4
set lmargin 10
do for [p = 1:panels] {
    eval panel(1, p)
    if (p == 1) { eval key_right } else { unset key }
    set title word(ptitles, p)
    plot for [i = 1:nf] kstar(i) u 1:2 w l \
             lc rgb fcol[(i - 1) % 6 + 1] lw 2 dt 2 t sprintf("k*/π, F = %s", word(forces, i)), \
         for [i = 1:nf] for [s = 1:series] f u ($1 == p && $2 == s && $4 == word(forces, i) + 0 && $7 == 1 ? \
             $3 + shift(i, s) : NaN):5 w p pt 5 ps 3.2 lc rgb "#d0d0d0" \
             t (uncertified && i == 1 && s == 1 ? "not certified (rest/evolving)" : ""), \
         for [i = 1:nf] for [s = 1:series] f u ($1 == p && $2 == s && $4 == word(forces, i) + 0 ? \
             $3 + shift(i, s) : NaN):5 w p pt (word(spt, (s - 1) % words(spt) + 1) + 0) ps 1.8 \
             lc rgb fcol[(i - 1) % 6 + 1] t sprintf("loops, F = %s, %s", word(forces, i), word(stitles, s))
}
unset multiplot
