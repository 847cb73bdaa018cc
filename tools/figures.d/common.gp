# Shared by the figure scripts (load "common.gp"): terminal, fonts, styles.
# tools/figures sets on the command line
#   term   pngcairo, or png where cairo is missing
#   out    the PNG to write
#   data   the folder of the .dat files
# and a script may set width and height (pixels, default 900 x 650) before
# loading this file.
if (!exists("width")) width = 900
if (!exists("height")) height = 650
set encoding utf8
if (term eq "pngcairo") {
    set terminal pngcairo size width,height enhanced font "Sans,12" linewidth 1.2
} else {
    set terminal png size width,height enhanced font "Sans,12"
}
set output out
set grid lc rgb "#dddddd"
set key box opaque samplen 3 spacing 1.2
set tics out nomirror
set border 3
set datafile commentschars "#"

# line styles: 1-3 the cases of a panel (colour), 9 the zero line
set style line 1 lc rgb "#1f77b4" lw 2 pt 7 ps 1.2
set style line 2 lc rgb "#d62728" lw 2 pt 5 ps 1.1
set style line 3 lc rgb "#2ca02c" lw 2 pt 9 ps 1.3
set style line 9 lc rgb "#555555" lw 1 dt 2
