/* Two catalogues side by side: the runs of one set-up and seed paired
 * across them, and where their final shapes differ. What it is for: one
 * sweep run under two near-contact models (or two resolutions) says which
 * outcomes depend on the model. Pairing sorts both tables by the inputs and
 * walks them together, O(n log n). */
#include "cat.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* In the catalogue's column order, which is the order pairs sort in. */
static const char *const key_names[CAT_DIFF_KEYS] = {
    "omega", "force", "delta", "shape", "mode", "k", "amplitude", "seed", "kT", "replica"};

/* A row to sort; qsort has no context argument, so each entry carries the
 * key columns. */
typedef struct entry {
    const cat_row *row;
    size_t index;
    const cat_column *const *keys;
} entry;

static int cmp_entry(const void *x, const void *y)
{
    const entry *a = x, *b = y;
    int c = cat_row_compare(a->row, b->row, a->keys, CAT_DIFF_KEYS);
    /* equal inputs in file order, so that a duplicate names its first row first */
    return c ? c : (a->index > b->index) - (a->index < b->index);
}

static entry *sorted(const cat_row *rows, size_t n, const cat_column *const *keys)
{
    entry *e = malloc(n * sizeof *e + 1);
    if (!e) return NULL;
    for (size_t i = 0; i < n; i++) e[i] = (entry){&rows[i], i, keys};
    qsort(e, n, sizeof *e, cmp_entry);
    return e;
}

/* "omega 1000, force 0, ...". */
static void describe(const cat_row *row, const cat_column *const *keys, char *buf, size_t size)
{
    size_t at = 0;
    buf[0] = '\0';
    for (size_t k = 0; k < CAT_DIFF_KEYS && at < size; k++) {
        const char *sep = k ? ", " : "";
        if (keys[k]->type == CAT_COL_STRING)
            at += (size_t)snprintf(buf + at, size - at, "%s%s %s", sep, keys[k]->name,
                                   cat_row_string(row, keys[k]));
        else
            at += (size_t)snprintf(buf + at, size - at,
                                   keys[k]->type == CAT_COL_DOUBLE ? "%s%s %.12g" : "%s%s %.0f",
                                   sep, keys[k]->name, cat_row_number(row, keys[k]));
    }
}

/* The first two rows of equal inputs in one sorted table, as an error. */
static int check_unique(const entry *e, size_t n, const char *name, cat_error *err)
{
    for (size_t i = 1; i < n; i++) {
        if (cat_row_compare(e[i - 1].row, e[i].row, e[i].keys, CAT_DIFF_KEYS)) continue;
        char inputs[512];
        describe(e[i].row, e[i].keys, inputs, sizeof inputs);
        return cat_error_set(err, CAT_EINVAL,
                             "%s: runs %s and %s have the same inputs (%s): diff pairs runs by "
                             "them, so each must occur once",
                             name, e[i - 1].row->run_id, e[i].row->run_id, inputs);
    }
    return CAT_OK;
}

static int cmp_pair(const void *x, const void *y)
{
    const cat_pair *a = x, *b = y;
    return (a->a > b->a) - (a->a < b->a);
}

static void count_pair(cat_diff *d, const cat_row *a, const cat_row *b, cat_pair *p)
{
    p->class_differs = strcmp(a->class_name, b->class_name) != 0;
    p->loops_differ = a->class_name[0] && b->class_name[0] && a->loops != b->loops;
    d->class_differs += (size_t)p->class_differs;
    d->loops_differ += (size_t)p->loops_differ;
    if (!p->class_differs && !p->loops_differ) return;
    d->differ++;
    d->lower_energy_a += a->energy_final < b->energy_final;
    d->lower_energy_b += b->energy_final < a->energy_final;
}

int cat_diff_rows(const cat_row *a, size_t na, const cat_row *b, size_t nb, const char *name_a,
                  const char *name_b, cat_diff *out, cat_error *err)
{
    memset(out, 0, sizeof *out);
    for (size_t k = 0; k < CAT_DIFF_KEYS; k++) out->keys[k] = cat_column_find(key_names[k]);
    entry *ea = sorted(a, na, out->keys), *eb = sorted(b, nb, out->keys);
    size_t most = na < nb ? na : nb;
    out->pairs = malloc(most * sizeof *out->pairs + 1);
    int rc = ea && eb && out->pairs ? CAT_OK : cat_error_set(err, CAT_ENOMEM, "out of memory");
    if (!rc) rc = check_unique(ea, na, name_a ? name_a : "A", err);
    if (!rc) rc = check_unique(eb, nb, name_b ? name_b : "B", err);
    for (size_t i = 0, j = 0; !rc && (i < na || j < nb);) {
        int c = i == na   ? 1
                : j == nb ? -1
                          : cat_row_compare(ea[i].row, eb[j].row, out->keys, CAT_DIFF_KEYS);
        if (c < 0) {
            out->only_in_a++;
            i++;
        } else if (c > 0) {
            out->only_in_b++;
            j++;
        } else {
            cat_pair *p = &out->pairs[out->npairs++];
            p->a = ea[i].index;
            p->b = eb[j].index;
            count_pair(out, ea[i++].row, eb[j++].row, p);
        }
    }
    free(ea);
    free(eb);
    if (rc) {
        cat_diff_free(out);
        return rc;
    }
    qsort(out->pairs, out->npairs, sizeof *out->pairs, cmp_pair);
    return CAT_OK;
}

void cat_diff_free(cat_diff *d)
{
    free(d->pairs);
    d->pairs = NULL;
    d->npairs = 0;
}
