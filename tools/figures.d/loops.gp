# Loop count of the final shape against Omega, one colour per end force F and
# one symbol per initial shape, beside k*/pi of eq. dispersion at the same F
# (the number of half-wavelengths of the fastest mode along the filament).
# A final shape that is not a certified stable one (status rest, evolving, ...:
# docs/catalogue.md) sits on a grey square, as in phase.png. Set by
# tools/figures: panels, ptitles (quoted words), forces (words), source.
# Data: loops.dat (panel omega force loops class uncertified),
# loops-kstar-F<F>.dat (omega k_star/pi).
width = 1400  # the key beside the plot
load "common.gp"
array fcol[6] = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"]
array ppt[4] = [7, 5, 9, 11]
nf = words(forces)
f = data."/loops.dat"

set title sprintf("Loops of the final shape against Ω (%s), and k*/π of eq. dispersion", source)
set xlabel sprintf("elastocapillary number Ω  (symbols of one Ω spread over ±%.0f)", (nf * panels - 1) / 2.0 * 30)
set ylabel "loops of the final shape;  k*/π"
set autoscale xy
stats f u 2 nooutput
set xrange [0:STATS_max * 1.04]
stats f u 6 nooutput
uncertified = STATS_sum > 0
set yrange [0:*]
# outside the plot: inside it hid the k*/pi curves
set key outside right top
# the symbols of each (F, initial shape) are shifted a little in Omega so that
# equal counts do not hide each other
n = nf * panels
shift(i, p) = ((i - 1) * panels + p - (n + 1) / 2.0) * 30
plot for [i = 1:nf] sprintf("%s/loops-kstar-F%s.dat", data, word(forces, i)) u 1:2 w l \
         lc rgb fcol[(i - 1) % 6 + 1] lw 2 dt 2 t sprintf("k*/π, F = %s", word(forces, i)), \
     for [i = 1:nf] for [p = 1:panels] f u ($1 == p && $3 == word(forces, i) + 0 && $6 == 1 ? \
         $2 + shift(i, p) : NaN):4 w p pt 5 ps 3.2 lc rgb "#d0d0d0" \
         t (uncertified && i == 1 && p == 1 ? "not certified (rest/evolving)" : ""), \
     for [i = 1:nf] for [p = 1:panels] f u ($1 == p && $3 == word(forces, i) + 0 ? \
         $2 + shift(i, p) : NaN):4 w p pt ppt[(p - 1) % 4 + 1] ps 1.8 \
         lc rgb fcol[(i - 1) % 6 + 1] t sprintf("loops, F = %s, %s", word(forces, i), word(ptitles, p))
