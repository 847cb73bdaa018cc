# Fig. 5a-d: the energy E(t) of the paper's long-time scenes, numbered marks
# at chosen snapshots, and below it one row per run of the filament's shape at
# those marks. Set by tools/figures: panel ('a'-'d'), cases (the runs, quoted
# words), titles (their legend entries, quoted words), heading, preset, tscale
# (the time unit of the axis) and, for panel d, tswitch (the time the force is
# switched on): panel d has two time axes, the folding from t = 0 and the
# unfolding from tswitch.
# Data (tools/figures fig5_case): CASE-energy.dat (t E E_bending
# E_capillary), CASE-marks.dat (mark snapshot t E class loops) and
# CASE-shape-J.dat (x y, with "# label:" and "# class:" lines).
nc = words(cases)
top = 470.0
row = 215.0
width = 1300
height = top + nc * row
load "common.gp"

energy(i) = sprintf("%s/%s-energy.dat", data, word(cases, i))
marks(i) = sprintf("%s/%s-marks.dat", data, word(cases, i))
shape(i, j) = sprintf("%s/%s-shape-%d.dat", data, word(cases, i), j)
exponent = floor(log10(tscale) + 1e-9)
tunit = sprintf("10^{%d}", exponent)

# subtitle, when set, replaces the preset note (a scene run without the stop)
if (!exists("subtitle")) subtitle = preset." preset, stopped at equilibrium"
set multiplot title heading." (".subtitle.")" font ",14"

# ------------------------------------------------------------ energy panel(s)
set ylabel "energy E  [B/L]"
set key top right
set lmargin 12
set bmargin 4
if (panel ne "d") {
    set origin 0, 1 - top / height
    set size 1, (top - 30) / height
    set xlabel sprintf("time t / %s  [ζL^4/B]", tunit)
    # where the caller names a rise of the first run's energy (rise_t0 to
    # rise_t1, the why in rise_note), an arrow to its top with the rise
    # measured on the trace
    if (exists("rise_note")) {
        stats energy(1) u ($1 >= rise_t0 && $1 <= rise_t1 ? $1 : NaN):2 nooutput
        set arrow 1 from graph 0.42, graph 0.62 to first STATS_pos_max_y / tscale, first STATS_max_y \
            lw 1.5 lc rgb "#444444" front
        set label 1 sprintf("E rises by %.0f: %s", STATS_max_y - STATS_min_y, rise_note) \
            at graph 0.42, graph 0.62 offset char 0.5, 0.5 left font ",11" front
    }
    plot for [i = 1:nc] energy(i) u ($1 / tscale):2 w l ls i t word(titles, i), \
         for [i = 1:nc] marks(i) u ($3 / tscale):4 w p ls i pt 6 ps 2 lw 1.5 notitle, \
         for [i = 1:nc] marks(i) u ($3 / tscale):4:(sprintf("%d", $1)) w labels \
             offset char 1.2, 1 tc ls i font ",11" notitle
    unset arrow 1
    unset label 1
} else {
    # the run rests between the two windows (the solver skips to the change of force)
    set origin 0, 1 - top / height
    set size 0.5, (top - 30) / height
    set title "folding, F = 0"
    set xlabel sprintf("time t / %s  [ζL^4/B]", tunit)
    plot energy(1) u ($1 < tswitch ? $1 / tscale : NaN):2 w l ls 1 t "E (F = 0)", \
         marks(1) u ($3 < tswitch ? $3 / tscale : NaN):4 w p ls 1 pt 6 ps 2 lw 1.5 notitle, \
         marks(1) u ($3 < tswitch ? $3 / tscale : NaN):4:(sprintf("%d", $1)) w labels \
             offset char 1.2, 1 tc ls 1 font ",11" notitle
    set origin 0.5, 1 - top / height
    set title "unfolding, F = 3500: E includes the work of the end forces,\nE_b + E_c (bending and capillary) does not" font ",11"
    set xlabel sprintf("(t - %.3g) / %s  [ζL^4/B]", tswitch, tunit)
    # two axes: the work of the end force takes E far below E_b + E_c
    set key at graph 0.98, graph 0.62 right
    set ylabel "E  [B/L]  (black, dashed)"
    set y2label "E_b + E_c  [B/L]  (red)" tc ls 2
    set y2tics tc ls 2 nomirror
    set rmargin 10
    plot energy(1) u ($1 >= tswitch ? ($1 - tswitch) / tscale : NaN):2 w l lc rgb "black" lw 2 dt 2 \
             t "E (left axis)", \
         energy(1) u ($1 >= tswitch ? ($1 - tswitch) / tscale : NaN):($3 + $4) axes x1y2 w l ls 2 \
             t "E_b + E_c (right axis)", \
         marks(1) u ($3 >= tswitch ? ($3 - tswitch) / tscale : NaN):4 w p lc rgb "black" pt 6 ps 2 \
             lw 1.5 notitle, \
         marks(1) u ($3 >= tswitch ? ($3 - tswitch) / tscale : NaN):4:(sprintf("%d", $1)) \
             w labels offset char 1.2, 1 tc rgb "black" font ",11" notitle
    unset title
    unset y2label
    unset y2tics
}

# ---------------------------------------------- one row of shapes per run
# Each shape in its own window (thumb.gp); the row's run named on the left.
array rowcol[3] = ["#1f77b4", "#d62728", "#2ca02c"]
slots = 7
left = 0.13
unset xlabel
unset ylabel
unset key
unset tics
unset border
unset grid
set lmargin 0.5
set rmargin 0.5
set tmargin 2.6
set bmargin 0.3
do for [i = 1:nc] {
    set autoscale xy  # stats counts only the points inside fixed ranges
    stats marks(i) u 1 nooutput
    nm = STATS_records
    y0 = 1 - (top + i * row) / height
    colour = rowcol[i]
    set label 10 word(titles, i) at screen left / 2, screen y0 + 0.5 * row / height center \
        tc rgb colour font ",11"
    do for [j = 1:nm] {
        f = shape(i, j)
        set origin left + (j - 1) * (1 - left) / slots, y0
        set size ratio -1 (1 - left) / slots, row / height
        load "thumb.gp"
        unset label 10
    }
}
unset multiplot
