# Fig. 2a/2b: growth rate sigma(k) of a sine seed for two Omega at one F.
# Set by tools/figures: panel, force, w1, w2 (the two Omega), ylo/yhi (range of
# the upper plot, in units of 10^3) and zxhi, zlo, zhi (the lower plot, a zoom
# on sigma = 0 where the sign of sigma is decided; k up to zxhi pi).
height = 1000
load "common.gp"
case(w) = sprintf("%s/fig2-W%d-F%d", data, w, force)
pi = 4 * atan(1)

set multiplot layout 2, 1 title sprintf("Fig. 2%s: growth rate of the sine seed y = a_0 sin(ks), F = %d", panel, force)
set xlabel "wavenumber k"
set xrange [0:10 * pi]
set xtics ("0" 0)
do for [n = 2:10:2] { set xtics add (sprintf("%dπ", n) n * pi) }

# the curves of both panels, sigma in units of sc
CURVES = 'case(w1)."-analytic.dat" u 1:($2/sc) w l ls 1 t sprintf("Ω = %d: eq. dispersion", w1), \
    case(w1)."-linear.dat"  u 1:($2/sc) w l ls 1 dt 2 lw 1.5 t "exact linear rate of the seed", \
    case(w1)."-numeric.dat" u 1:($2/sc) w p ls 1 t "protocol: M = 2000, Δt = 10^{-9}, 10 steps", \
    case(w2)."-analytic.dat" u 1:($2/sc) w l ls 2 t sprintf("Ω = %d: eq. dispersion", w2), \
    case(w2)."-linear.dat"  u 1:($2/sc) w l ls 2 dt 2 lw 1.5 t "exact linear rate of the seed", \
    case(w2)."-numeric.dat" u 1:($2/sc) w p ls 2 t "protocol: M = 2000, Δt = 10^{-9}, 10 steps"'

sc = 1e3
set ylabel "growth rate σ / 10^3"
set yrange [ylo:yhi]
set key bottom left
plot 0 notitle ls 9, @CURVES

set title "zoom on σ = 0"
unset key
set xrange [0:zxhi * pi]
set xtics ("0" 0, "π" pi)
do for [n = 2:zxhi] { set xtics add (sprintf("%dπ", n) n * pi) }
sc = 1
set ylabel "growth rate σ"
set yrange [zlo:zhi]
plot 0 notitle ls 9, @CURVES
unset multiplot
