# The colour and point type of each final class, in the order of `classes`
# (set by tools/figures: straight arc wavy hairpin needle racquet loop
# accordion other none; none is a run without a final shape). Loaded by the
# catalogue figures.
array ccol[10] = ["#7f7f7f", "#8c564b", "#e377c2", "#17becf", "#bcbd22", \
                  "#ff7f0e", "#2ca02c", "#1f77b4", "#9467bd", "#000000"]
array cpt[10] = [4, 6, 8, 10, 12, 14, 7, 5, 9, 2]
