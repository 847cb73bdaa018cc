# Folds of folds (docs/shapes.md, docs/validation.md section 9): the hairpin
# of configs/long/hairpin-1e5.json (Omega = 1e5, epsilon = 2e-3) folding.
# Left, against time, the folds (antiparallel bands) of the first generation
# and of the second (a fold of a strand already zipped to another: its band
# lies within one side of another band); right, the snapshot with the most
# folds of folds, each station coloured by the deepest generation of a band
# that holds it. Data: generations.dat, generations-shape.dat (tools/figures).
width = 1400
height = 620
load "common.gp"
set multiplot layout 1,2 title "Folds of folds: the hairpin at Ω = 10^5, ε = 2·10^{-3} (configs/long/hairpin-1e5.json)" font ",13"
set xlabel "t / 10^{-7}"
set ylabel "folds (antiparallel contact bands)"
set key top left
set yrange [0:*]
plot sprintf("%s/generations.dat", data) u ($1 * 1e7):4 w lp ls 1 pt 7 ps 0.6 t "first generation", \
     "" u ($1 * 1e7):5 w lp ls 2 pt 7 ps 0.6 t "second generation (folds of folds)", \
     "" u ($1 * 1e7):2 w l ls 9 t "all folds"
unset xlabel
unset ylabel
set size ratio -1
unset key
set format x ""
set format y ""
set title system(sprintf("head -1 %s/generations-shape.dat | sed 's/.*(t = \\(.*\\)).*/t = \\1/'", data))
set palette defined (0 '#b0b0b0', 1 '#1f5fbf', 2 '#d62728', 3 '#2ca02c')
set cbrange [0:3]
set cbtics ("none" 0, "1" 1, "2" 2, "3" 3)
set cblabel "generation"
plot sprintf("%s/generations-shape.dat", data) u 1:2:3 w p pt 7 ps 0.35 lc palette
unset multiplot
