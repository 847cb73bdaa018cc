# A grid of equal panels with one key right of it, for the catalogue figures
# (load "panels.gp" before common.gp). The script sets cols and rows, the
# panel's size cw x ch and the key's column kw (pixels); this sets width and
# height. The key sits outside every panel so that all of them, the last
# column's too, keep the same plot area and line up.
width = cols * cw + kw
height = rows * ch
# eval panel(c, r): the next plot goes in column c, row r (from the top left)
panel(c, r) = sprintf("set origin %.8g, %.8g; set size %.8g, %.8g", \
    (c - 1.0) * cw / width, (rows - r) * 1.0 * ch / height, 1.0 * cw / width, 1.0 * ch / height)
# eval key_right: the key of the next plot at the top of the key's column
key_right = sprintf("set key at screen %.8g, %.8g left top", (cols * cw + 10.0) / width, \
    1 - 60.0 / height)
