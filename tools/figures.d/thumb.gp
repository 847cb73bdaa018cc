# One filament shape in a square window, for the rows of Fig. 5 and the
# gallery: `load "thumb.gp"` with f (the shape file: x y, a "# label:" and a
# "# class:" line) and colour (an rgb string) set, after setting the origin
# and size of the window. The two lines make the title; a bar shows 0.1 L and a
# dot the end s = 0.
line(name) = system("sed -n 's/^# ".name.": //p' '".f."'")
set autoscale xy
stats f u 1:2 nooutput
cx = (STATS_min_x + STATS_max_x) / 2
cy = (STATS_min_y + STATS_max_y) / 2
dx = STATS_max_x - STATS_min_x
dy = STATS_max_y - STATS_min_y
h = (dx > dy ? dx : dy) / 2 * 1.1 + 0.03
set xrange [cx - h:cx + h]
set yrange [cy - h:cy + h]
set title line("label")."\n".line("class") font ",9" tc rgb colour noenhanced
set arrow 1 from cx - 0.9 * h, cy - 0.85 * h rto 0.1, 0 nohead lw 2 lc rgb "#444444" front
set label 1 "0.1 L" at cx - 0.9 * h, cy - 0.72 * h font ",8" tc rgb "#444444"
plot f u 1:2 w l lw 2 lc rgb colour, f u 1:2 every ::0::0 w p pt 7 ps 0.6 lc rgb "black"
