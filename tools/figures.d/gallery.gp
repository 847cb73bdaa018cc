# Gallery: the final shape of every run of a catalogue, one row per (initial
# shape, F), one column per Omega, each shape in its own window (thumb.gp)
# drawn in the colour of its class (classes.gp; black: no final shape, the
# last finite one of a diverged run); a final shape that is not a certified
# stable one (status rest, evolving, ...: docs/catalogue.md) has a grey window
# and its status beside the class. Set by tools/figures: rows, cols,
# rshapes (each row's initial shape, quoted words), rforces (its F), classes,
# source. Data: gallery-R-C.dat.
cell = 170.0
head = 50.0
left = 150.0
width = left + cols * cell < 900 ? 900 : left + cols * cell  # room for the title
height = head + rows * cell
load "common.gp"
load "classes.gp"
have_file(file) = system("[ -f '".file."' ] && echo 1 || echo 0") + 0
class_of(file) = system("sed -n 's/^# class: \\([a-z]*\\).*/\\1/p' '".file."'")
uncertified_of(file) = system("sed -n 's/^# uncertified: //p' '".file."'") + 0

set multiplot title sprintf("Final shapes of %s (colour: class, as in phase.png; grey window: not certified; bar: 0.1 L)", \
    source) font ",14"
unset key
unset tics
unset border
unset grid
set lmargin 0.5
set rmargin 0.5
set tmargin 2.6
set bmargin 0.3
do for [r = 1:rows] {
    y0 = 1 - (head + r * cell) / height
    set label 10 word(rshapes, r)."\nF = ".word(rforces, r) at screen 0.5 * left / width, screen y0 + 0.5 * cell / height \
        center font ",10"
    do for [c = 1:cols] {
        f = sprintf("%s/gallery-%d-%d.dat", data, r, c)
        if (have_file(f)) {
            name = class_of(f)
            colour = ccol[words(classes)]
            do for [k = 1:words(classes)] {
                if (word(classes, k) eq name) { colour = ccol[k] }
            }
            set origin (left + (c - 1) * cell) / width, y0
            set size ratio -1 cell / width, cell / height
            if (uncertified_of(f)) {
                set object 2 rect from graph 0, graph 0 to graph 1, graph 1 behind \
                    fc rgb "#e4e4e4" fs solid noborder
            }
            load "thumb.gp"
            unset object 2
            unset label 10
        }
    }
}
unset multiplot
