# Sourced by tools/figures and the helpers in tools/figures.d, after they set
# ROOT (the checkout): the paths, the number of parallel jobs and small shared
# functions. POSIX sh. The environment may set
#   BIN          where the commands are (default: bin of the checkout)
#   FIGURES      output folder (default: figures of the checkout)
#   FIG_JOBS     parallel jobs for xargs -P (default 2)

BIN=${BIN:-$ROOT/bin}
FIGURES=${FIGURES:-$ROOT/figures}
FIG_JOBS=${FIG_JOBS:-2}
FIGD=$ROOT/tools/figures.d
export BIN FIGURES FIG_JOBS

log() { echo "figures: $*" >&2; }

# run_kept DIR NAME: runs the scene DIR/NAME.json.new into DIR/NAME.h5 (its
# stderr in DIR/NAME.log), the scene kept as DIR/NAME.json, and logs its
# status; a run file newer than bin/filament made from the same scene is kept
# instead (the same code on the same scene gives the same file). Exits if the
# run fails.
run_kept() {
    _dir=$1 _name=$2
    if [ -f "$_dir/$_name.h5" ] && [ -n "$(find "$_dir/$_name.h5" -newer "$BIN/filament")" ] &&
        cmp -s "$_dir/$_name.json.new" "$_dir/$_name.json"; then
        rm "$_dir/$_name.json.new"
        log "$_name: kept $_dir/$_name.h5"
        return 0
    fi
    mv "$_dir/$_name.json.new" "$_dir/$_name.json"
    _summary=$("$BIN/filament" run "$_dir/$_name.json" -o "$_dir/$_name.h5" --force --json \
        2>"$_dir/$_name.log") || { log "$_name: filament run failed (see $_dir/$_name.log)"; exit 1; }
    log "$_name: $(printf '%s\n' "$_summary" | jq -r '"\(.status) at t = \(.t) after \(.wall_s * 10 | round / 10) s"')"
}

# noise_scene OMEGA SEED T_END SNAPSHOTS: the scene of
# configs/long/straight-1e5.json (a straight filament with noise of 1e-6 in
# its first 256 sine modes, epsilon = 2e-3, M = 2000, the implicit step) at
# OMEGA with SEED, to T_END with SNAPSHOTS snapshots and no stop, on stdout
noise_scene() {
    jq --argjson w "$1" --argjson s "$2" --argjson t "$3" --argjson n "$4" \
        '.omega = $w | .seed = $s | .t_end = $t | .output = {"every": ($t / $n)} |
         del(.equilibrium, .comment)' "$ROOT/configs/long/straight-1e5.json"
}

# pi_multiples N: the wavenumbers n pi, n = 1..N, one per line
pi_multiples() {
    awk -v n="$1" 'BEGIN { for (i = 1; i <= n; i++) printf "%.17g\n", i * atan2(0, -1) }'
}

# grid A B STEP: A, A+STEP, ... <= B (to rounding), one per line
grid() {
    awk -v a="$1" -v b="$2" -v h="$3" 'BEGIN { for (i = 0; a + i * h <= b + 1e-9 * h; i++) printf "%.10g\n", a + i * h }'
}

# sorted CMD ARGS...: runs CMD ARGS LINE for each line of stdin (the words of
# the line as separate arguments), FIG_JOBS at a time, and prints the output
# sorted numerically; exits if any job failed. Keep it last in a pipeline, so
# that set -e sees its status.
sorted() {
    _out=$(mktemp)
    if ! xargs -P "$FIG_JOBS" -L 1 "$@" > "$_out"; then
        rm -f "$_out"
        log "a job of $1 failed"
        exit 1
    fi
    sort -g "$_out"
    rm -f "$_out"
}

# around PRE [POST]: each line of stdin as "PRE line POST" (argument lines for
# sorted; no trailing blank, which xargs -L would read as a continued line)
around() {
    awk -v pre="$1" -v post="${2:-}" '{ print pre " " $0 (post == "" ? "" : " " post) }'
}

# linear OMEGA FORCE FILTER [K...]: `filament linear` (with --k K for each K),
# its JSON through jq -r FILTER; exits if the command fails
linear() {
    _w=$1 _f=$2 _filter=$3
    shift 3
    for _k in "$@"; do set -- "$@" --k "$_k"; shift; done
    _json=$("$BIN/filament" linear --omega "$_w" --force "$_f" "$@")
    printf '%s\n' "$_json" | jq -r "$_filter"
}

# h5values FILE DATASET: the values of an HDF5 dataset (h5dump of
# hdf5-tools), one per line in storage order (row-major), 17 digits
h5values() {
    _h5=$(mktemp)
    h5dump -y -w 0 -m '%.17g' -d "$2" -o "$_h5" "$1" > /dev/null
    awk '{ gsub(/,/, " "); for (i = 1; i <= NF; i++) print $i }' "$_h5"
    rm -f "$_h5"
}

# h5columns FILE DATASET...: one-dimensional datasets of the same length side
# by side, one row per element
h5columns() {
    _file=$1 _cols=
    shift
    for _d in "$@"; do
        _c=$(mktemp)
        h5values "$_file" "$_d" > "$_c"
        _cols="$_cols $_c"
    done
    # shellcheck disable=SC2086 # one temporary file per column
    paste -d ' ' $_cols
    # shellcheck disable=SC2086
    rm -f $_cols
}

# h5snapshot FILE K: snapshot K of a run file (negative: from the end) as
# lines "x y", one per station, 17 digits
h5snapshot() {
    _dims=$(h5dump -H -d /particles/filament/position/value "$1" |
        sed -n 's/.*SIMPLE { ( \([0-9]*\), \([0-9]*\), 2 ).*/\1 \2/p')
    _snap=$2 _nsnap=${_dims% *} _nst=${_dims#* }
    [ "$_snap" -ge 0 ] || _snap=$((_nsnap + _snap))
    _h5=$(mktemp)
    h5dump -d /particles/filament/position/value -s "$_snap,0,0" -c "1,$_nst,2" -m '%.17g' -y -w 0 \
        -o "$_h5" "$1" > /dev/null
    tr -s ', \n\t' '\n\n\n\n' < "$_h5" | grep -v '^$' | paste -d ' ' - -
    rm -f "$_h5"
}

# h5attr FILE NAME: the scalar attribute NAME of a run file's /parameters
# (a string without its quotes, or a number)
h5attr() {
    h5dump -w 0 -m '%.17g' -a "/parameters/$2" "$1" | sed -n 's/^ *(0): //p' | sed 's/^"\(.*\)"$/\1/'
}
