/* The columns of /runs: one table drives the HDF5 compound type, the --where
 * filters, the JSON and the CSV, so a new column is one line here. */
#include "cat.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#define STR(f, u, d) {#f, CAT_COL_STRING, offsetof(cat_row, f), sizeof(((cat_row *)0)->f), u, d, 0}
#define NUM(f, t, u, d) {#f, t, offsetof(cat_row, f), sizeof(((cat_row *)0)->f), u, d, 0}
/* A column added after catalogues were written without it. */
#define ADDED(f, t, u, d) \
    {#f, t, offsetof(cat_row, f), sizeof(((cat_row *)0)->f), u, d, CAT_ABSENT_NAN}
/* ... one whose absence meant the input's default, 0. */
#define ADDED_ZERO(f, t, u, d) \
    {#f, t, offsetof(cat_row, f), sizeof(((cat_row *)0)->f), u, d, CAT_ABSENT_ZERO}

static const cat_column columns[] = {
    STR(run_id, "", "16 hex digits identifying the run (hash of its parameters)"),
    NUM(omega, CAT_COL_DOUBLE, "", "elastocapillary number Omega"),
    NUM(force, CAT_COL_DOUBLE, "", "end pulling force F (F0 = -F e, F1 = F e)"),
    NUM(delta, CAT_COL_DOUBLE, "L", "capillary cut-off delta = a/L"),
    STR(shape, "", "name of the initial shape"),
    NUM(mode, CAT_COL_INT, "", "mode number of the initial shape"),
    NUM(k, CAT_COL_DOUBLE, "1/L", "wavenumber of the initial shape"),
    NUM(amplitude, CAT_COL_DOUBLE, "L", "amplitude of the initial shape"),
    NUM(seed, CAT_COL_INT64, "", "random seed of the initial noise"),
    ADDED_ZERO(kT, CAT_COL_DOUBLE, "B/L",
               "temperature of the thermal noise (docs/model.md); 0: a deterministic run"),
    ADDED_ZERO(replica, CAT_COL_INT64, "",
               "which thermal trajectory of the scene: with seed, the key of the noise"),
    STR(preset, "", "resolution preset"),
    NUM(M, CAT_COL_INT, "", "grid intervals (M + 1 stations)"),
    STR(status, "",
        "ok, stable (a certified stable shape), rest, evolving, diverged, time_limit, "
        "step_limit, interrupted, saddle (t_end reached leaving a saddle) or failed; equilibrium: an uncertified rest, from catalogues before the "
        "certified stop"),
    {"class", CAT_COL_STRING, offsetof(cat_row, class_name), sizeof(((cat_row *)0)->class_name),
     "", "shape class of the final shape (docs/shapes.md), empty without one", 0},
    NUM(loops, CAT_COL_INT, "", "closed loops of the final shape"),
    NUM(folds, CAT_COL_INT, "", "folds (hairpin turns) of the final shape"),
    NUM(contacts, CAT_COL_INT, "", "contact bands of the final shape"),
    NUM(energy_initial, CAT_COL_DOUBLE, "B/L", "total energy at t = 0"),
    NUM(energy_final, CAT_COL_DOUBLE, "B/L", "total energy at t_final"),
    NUM(energy_bending, CAT_COL_DOUBLE, "B/L", "bending part of energy_final"),
    NUM(energy_capillary, CAT_COL_DOUBLE, "B/L", "capillary part of energy_final"),
    NUM(t_final, CAT_COL_DOUBLE, "zeta L^4/B", "time at the end of the run"),
    NUM(steps, CAT_COL_INT64, "", "time steps taken"),
    NUM(wall_s, CAT_COL_DOUBLE, "s", "wall-clock time of the run"),
    NUM(max_stretch, CAT_COL_DOUBLE, "", "max |1 - |x_s|| over the run"),
    ADDED(t_rest, CAT_COL_DOUBLE, "zeta L^4/B",
          "time of the rest that ended the run (certified when stable, unprobed when rest), "
          "NaN otherwise"),
    ADDED(probes, CAT_COL_INT, "", "stability probes made"),
    ADDED(escapes, CAT_COL_INT, "", "stability probes the state escaped from"),
    ADDED(generations, CAT_COL_INT, "",
          "fold generations of the final shape: 1 folds, 2 folds of folds (docs/shapes.md); 0 "
          "without a fold"),
    ADDED(contact_force, CAT_COL_STRING, "",
          "near-contact model of the scene: rule or barrier (docs/model.md)"),
    ADDED(contact_width, CAT_COL_DOUBLE, "epsilon",
          "the barrier's width (it acts below (2 + contact_width) epsilon); NaN for the rule"),
    ADDED(contact_drag, CAT_COL_DOUBLE, "",
          "the lubrication's coefficient between the barrier's tubes, in the strand's own drag "
          "(0: none); NaN for the rule"),
    ADDED(energy_rises, CAT_COL_INT64, "",
          "trace intervals in which the traced energy rose by more than 1e-5 |E| (the energy law, "
          "docs/model.md)"),
    ADDED(energy_checked, CAT_COL_INT64, "",
          "trace intervals checked for energy_rises (those without a kick or a change of force)"),
    ADDED(energy_rise_max, CAT_COL_DOUBLE, "B/L",
          "largest rise of the traced energy in one checked interval"),
    ADDED(newton_failures, CAT_COL_INT64, "",
          "implicit steps refused because Newton did not converge"),
    ADDED(growth, CAT_COL_DOUBLE, "B/(zeta L^4)",
          "with equilibrium.spectrum, the leading growth rate at the last candidate rest "
          "(docs/spectrum.md); NaN without a spectrum"),
    ADDED(unstable, CAT_COL_INT, "",
          "with equilibrium.spectrum, the eigenvalues above the margin at the last candidate "
          "rest; -1 without a spectrum"),
    ADDED(saddles, CAT_COL_INT, "",
          "with equilibrium.spectrum, the candidate rests found saddles, each kicked along its "
          "unstable mode"),
};

const cat_column *cat_columns(size_t *count)
{
    *count = sizeof columns / sizeof columns[0];
    return columns;
}

const cat_column *cat_column_find(const char *name)
{
    for (size_t i = 0; i < sizeof columns / sizeof columns[0]; i++)
        if (!strcmp(columns[i].name, name)) return &columns[i];
    return NULL;
}

double cat_row_number(const cat_row *row, const cat_column *col)
{
    const char *p = (const char *)row + col->offset;
    int32_t i32;
    int64_t i64;
    double d;
    switch (col->type) {
    case CAT_COL_INT: memcpy(&i32, p, sizeof i32); return i32;
    case CAT_COL_INT64: memcpy(&i64, p, sizeof i64); return (double)i64;
    case CAT_COL_DOUBLE: memcpy(&d, p, sizeof d); return d;
    case CAT_COL_STRING: break;
    }
    return 0.0;
}

const char *cat_row_string(const cat_row *row, const cat_column *col)
{
    return (const char *)row + col->offset;
}

int cat_row_compare(const cat_row *a, const cat_row *b, const cat_column *const *cols,
                    size_t ncols)
{
    for (size_t k = 0; k < ncols; k++) {
        int c;
        if (cols[k]->type == CAT_COL_STRING) {
            c = strcmp(cat_row_string(a, cols[k]), cat_row_string(b, cols[k]));
        } else if (cols[k]->type == CAT_COL_INT64) { /* every digit: a double has 53 bits */
            int64_t x, y;
            memcpy(&x, (const char *)a + cols[k]->offset, sizeof x);
            memcpy(&y, (const char *)b + cols[k]->offset, sizeof y);
            c = (x > y) - (x < y);
        } else {
            double x = cat_row_number(a, cols[k]), y = cat_row_number(b, cols[k]);
            c = isnan(x) || isnan(y) ? isnan(x) - isnan(y) : (x > y) - (x < y);
        }
        if (c) return c;
    }
    return 0;
}

#define CAT_X(id, name) name,
static const char *const statuses[CAT_NSTATUS] = {BASE_RUN_STATUSES(CAT_X) "failed",
                                                  "equilibrium"};
#undef CAT_X

const char *cat_status_name(int status)
{
    return status >= 0 && status < CAT_NSTATUS ? statuses[status] : NULL;
}

int cat_status_from_name(const char *name)
{
    return base_name_find(statuses, CAT_NSTATUS, name);
}

const char *cat_selection_name(enum cat_selection sel)
{
    return sel == CAT_SELECT_STABLE ? "stable" : "all";
}

int cat_row_selected(const cat_row *row, enum cat_selection sel)
{
    int s = cat_status_from_name(row->status);
    if (sel == CAT_SELECT_STABLE) return s == CAT_STATUS_STABLE;
    return s >= 0 && s != CAT_STATUS_DIVERGED && s != CAT_STATUS_FAILED;
}

/* No count is negative, and those of a final shape stay below
 * CAT_COUNT_MAX. */
static int check_counts(const cat_row *row, cat_error *err)
{
    const struct {
        const char *name;
        int64_t value, most;
    } counts[] = {
        {"loops", row->loops, CAT_COUNT_MAX - 1},
        {"folds", row->folds, CAT_COUNT_MAX - 1},
        {"contacts", row->contacts, CAT_COUNT_MAX - 1},
        {"generations", row->generations, CAT_COUNT_MAX - 1},
        {"M", row->M, INT32_MAX},
        {"probes", row->probes, INT32_MAX},
        {"escapes", row->escapes, INT32_MAX},
        {"steps", row->steps, INT64_MAX},
        {"energy_rises", row->energy_rises, INT64_MAX},
        {"energy_checked", row->energy_checked, INT64_MAX},
        {"newton_failures", row->newton_failures, INT64_MAX},
        {"saddles", row->saddles, INT32_MAX},
    };
    for (size_t i = 0; i < sizeof counts / sizeof counts[0]; i++)
        if (counts[i].value < 0 || counts[i].value > counts[i].most)
            return cat_error_set(err, CAT_EINVAL, "%s: %lld is not in [0, %lld]", counts[i].name,
                                 (long long)counts[i].value, (long long)counts[i].most);
    return CAT_OK;
}

int cat_row_check(const cat_row *row, cat_error *err)
{
    size_t n = strnlen(row->run_id, sizeof row->run_id);
    if (n != 16 || strspn(row->run_id, "0123456789abcdef") != 16)
        return cat_error_set(err, CAT_EINVAL, "run_id: '%.*s' is not 16 lowercase hex digits",
                             (int)n, row->run_id);
    size_t ncol;
    const cat_column *cols = cat_columns(&ncol);
    for (size_t i = 0; i < ncol; i++) {
        if (cols[i].type != CAT_COL_STRING) continue;
        if (!memchr((const char *)row + cols[i].offset, '\0', cols[i].size))
            return cat_error_set(err, CAT_EINVAL, "%s: longer than %zu characters", cols[i].name,
                                 cols[i].size - 1);
    }
    if (cat_status_from_name(row->status) < 0) {
        char known[256] = "";
        for (int i = 0; i < CAT_NSTATUS; i++)
            snprintf(known + strlen(known), sizeof known - strlen(known), "%s%s", i ? ", " : "",
                     statuses[i]);
        return cat_error_set(err, CAT_EINVAL, "status: '%s' is not one of %s", row->status,
                             known);
    }
    if (row->class_name[0] && cat_class_from_name(row->class_name) < 0)
        return cat_error_set(err, CAT_EINVAL, "class: '%s' is not a shape class",
                             row->class_name);
    return check_counts(row, err);
}
