# Fig. 3c: the most unstable wavenumber k*/pi of eq. dispersion over (Omega, F),
# with the contours k*/pi = 1, 2, ... and the stability boundary Omega_c(F).
load "common.gp"

# contour lines of the map into a datablock (grey NaN cells are left out)
set contour base
set cntrparam levels incremental 1, 1, 20
unset surface
set table $contours
splot data."/fig3c-kstar.dat" u 1:2:3 w l
unset table
unset contour

set title "Fig. 3c: most unstable mode k*/π of eq. dispersion"
set xlabel "elastocapillary number Ω"
set ylabel "end force F"
set cblabel "k*/π"
set xrange [0:5000]
set yrange [0:1000]
set cbrange [0:*]
# viridis-like
set palette defined (0 "#440154", 1 "#3b528b", 2 "#21918c", 3 "#5ec962", 4 "#fde725")
set grid front
set key bottom right opaque fc rgb "#aaaaaa"
set object 1 rectangle from graph 0, 0 to graph 1, 1 behind fc rgb "#cccccc" fs solid noborder
set label 1 "stable" at 600, 700 front
plot data."/fig3c-kstar.dat" u 1:2:3 w image notitle, \
     $contours u 1:2 w l lc rgb "white" lw 1 t "k*/π = 1, 2, ...", \
     data."/fig3c-omega-c.dat" u 2:1 w l lc rgb "black" lw 2 t "Ω_c(F)"
