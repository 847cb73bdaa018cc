/* Rows and bands as JSON, and the rows of a catalogue that match a --where:
 * what query, show, stats and export share (apart from main so that the
 * verbs and main do not call each other). */
#include "cat_cli.h"

#include <math.h>
#include <stdlib.h>

json_t *cli_real(double v) { return isfinite(v) ? json_real(v) : json_null(); }

json_t *cli_value_json(const cat_row *row, const cat_column *col)
{
    const char *p = (const char *)row + col->offset;
    switch (col->type) {
    case CAT_COL_STRING: return json_string(p);
    case CAT_COL_INT: return json_integer(*(const int32_t *)p);
    case CAT_COL_INT64: return json_integer(*(const int64_t *)p);
    case CAT_COL_DOUBLE: break;
    }
    return cli_real(cat_row_number(row, col));
}

json_t *cli_columns_json(const cat_row *row, const cat_column *const *cols, size_t ncols)
{
    json_t *o = json_object();
    for (size_t i = 0; i < ncols; i++)
        json_object_set_new(o, cols[i]->name, cli_value_json(row, cols[i]));
    return o;
}

json_t *cli_row_json(const cat_row *row)
{
    size_t ncol;
    const cat_column *col = cat_columns(&ncol);
    json_t *o = json_object();
    for (size_t i = 0; i < ncol; i++)
        json_object_set_new(o, col[i].name, cli_value_json(row, &col[i]));
    return o;
}

json_t *cli_band_json(const cat_band *b)
{
    return json_pack("{s:s s:[o,o] s:[o,o] s:o s:o s:o s:o s:b s:i}", "type",
                     b->parallel ? "parallel" : "antiparallel", "s_a", cli_real(b->a0),
                     cli_real(b->a1), "s_b", cli_real(b->b0), cli_real(b->b1), "length",
                     cli_real(b->length), "eye", cli_real(b->eye), "gap", cli_real(b->gap),
                     "alignment", cli_real(b->alignment), "loop", b->loop, "generation",
                     b->generation);
}

int cli_load_rows(const char *verb, const char *path, const char *where, cat_row **rows,
                  size_t *n)
{
    cat_error err = {0};
    cat_where *w = NULL;
    cat_catalogue *cat = NULL;
    *rows = NULL;
    *n = 0;
    int rc = where ? cat_where_parse(where, &w, &err) : CAT_OK;
    if (!rc) rc = cat_open(path, 0, &cat, &err);
    if (!rc) rc = cat_read_table(cat, rows, n, &err);
    cat_close(cat, NULL);
    if (!rc && w) {
        size_t kept = 0;
        for (size_t i = 0; i < *n; i++)
            if (cat_where_match(w, &(*rows)[i])) (*rows)[kept++] = (*rows)[i];
        *n = kept;
    }
    cat_where_free(w);
    if (rc) {
        free(*rows);
        *rows = NULL;
        return cli_fail(verb, base_exit_code(rc), "%s", err.msg);
    }
    return 0;
}
