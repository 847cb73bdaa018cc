# Speed against accuracy: the error measures of each resolution (the presets
# and the tolerances of tools/tradeoff) against the wall time of its run, one
# panel per table of the source. Set by tools/figures: tables, source. Data:
# tradeoff-N.dat ("# title:" and "# preset wall_s ERROR..." lines, then a row
# per resolution; errors without sign).
cols = tables > 1 ? 2 : 1
nrow = (tables + 1) / 2
height = 480 * nrow + 40
width = cols == 2 ? 1300 : 900
load "common.gp"
file(i) = sprintf("%s/tradeoff-%d.dat", data, i)
meta(i, key) = system(sprintf("sed -n 's/^# %s: //p' '%s'", key, file(i)))
names(i) = system(sprintf("sed -n 's/^# preset wall_s //p' '%s'", file(i)))
spaced(w) = system("echo '".w."' | tr _ ' '")

set multiplot layout nrow, cols title sprintf("Speed against accuracy of the resolutions (%s)", source) \
    font ",14" noenhanced
set xlabel "wall time of the run  [s]"
set ylabel "error (|value|, columns of the table)"
set logscale xy
set format x "10^{%T}"
set format y "10^{%T}"
set key top right noenhanced
do for [t = 1:tables] {
    set title meta(t, "title") noenhanced
    cn = names(t)
    # a reference's own error (0) falls off the log axis
    plot for [i = 1:words(cn)] file(t) u 2:(column(i + 2) > 0 ? column(i + 2) : NaN) w p ls i \
             ps 1.5 t spaced(word(cn, i)), \
         file(t) u 2:(column(3) > 0 ? column(3) : NaN):1 w labels offset char 0, 1 font ",9" \
             noenhanced notitle
}
unset multiplot
