/* Rows and bands as JSON, and the rows of a catalogue that match a --where:
 * what query, show, stats and export share (apart from main so that the
 * verbs and main do not call each other). */
#include "cat_cli.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

json_t *cli_real(double v) { return isfinite(v) ? json_real(v) : json_null(); }

void cli_text_put(cli_text *t, const char *s, size_t n)
{
    if (t->len + n + 1 > t->cap) {
        size_t cap = t->cap ? t->cap : 4096;
        while (cap < t->len + n + 1) cap *= 2;
        char *p = realloc(t->s, cap);
        if (!p) {
            t->failed = 1;
            return;
        }
        t->s = p;
        t->cap = cap;
    }
    memcpy(t->s + t->len, s, n);
    t->len += n;
    t->s[t->len] = '\0';
}

/* The length of the valid UTF-8 sequence at s (1 to 4), or 0. */
static size_t utf8_length(const unsigned char *s)
{
    size_t n = s[0] < 0xc2 ? 0 : s[0] < 0xe0 ? 2 : s[0] < 0xf0 ? 3 : s[0] < 0xf5 ? 4 : 0;
    for (size_t i = 1; i < n; i++)
        if ((s[i] & 0xc0) != 0x80) return 0;
    /* overlong forms, surrogates and code points past U+10FFFF */
    if ((n == 3 && s[0] == 0xe0 && s[1] < 0xa0) || (n == 3 && s[0] == 0xed && s[1] >= 0xa0) ||
        (n == 4 && s[0] == 0xf0 && s[1] < 0x90) || (n == 4 && s[0] == 0xf4 && s[1] >= 0x90))
        return 0;
    return n;
}

/* A JSON string as jansson writes one (quotes, backslashes and control
 * characters escaped, UTF-8 as it is), except that a byte that is not
 * UTF-8 becomes U+FFFD: jansson refuses such a string and the key went
 * missing. */
static void text_string(cli_text *t, const char *str)
{
    const unsigned char *s = (const unsigned char *)str;
    cli_text_put(t, "\"", 1);
    while (*s) {
        size_t n = 0;
        while (s[n] >= 0x20 && s[n] < 0x80 && s[n] != '"' && s[n] != '\\') n++;
        cli_text_put(t, (const char *)s, n);
        s += n;
        if (!*s) break;
        char esc[8];
        if (*s >= 0x80) {
            size_t u = utf8_length(s);
            if (u) cli_text_put(t, (const char *)s, u);
            else cli_text_put(t, "\\ufffd", 6);
            s += u ? u : 1;
            continue;
        }
        const char *short_form = *s == '"' ? "\\\"" : *s == '\\' ? "\\\\" : *s == '\n' ? "\\n"
                               : *s == '\t' ? "\\t" : *s == '\r' ? "\\r" : *s == '\b' ? "\\b"
                               : *s == '\f' ? "\\f" : NULL;
        if (short_form) cli_text_put(t, short_form, 2);
        else cli_text_put(t, esc, (size_t)snprintf(esc, sizeof esc, "\\u%04X", *s));
        s++;
    }
    cli_text_put(t, "\"", 1);
}

/* An integer in decimal (printf's parsing of its format cost a tenth of
 * `query`). */
static void text_integer(cli_text *t, long long v)
{
    char buf[24], *p = buf + sizeof buf;
    unsigned long long u = v < 0 ? 0ull - (unsigned long long)v : (unsigned long long)v;
    do *--p = (char)('0' + u % 10);
    while (u /= 10);
    if (v < 0) *--p = '-';
    cli_text_put(t, p, (size_t)(buf + sizeof buf - p));
}

/* A double as jansson writes it at JSON_REAL_PRECISION(17): %.17g, ".0"
 * after an integer, the exponent without '+' and leading zeros; null for
 * NaN and infinities. */
static void text_real(cli_text *t, double v)
{
    char buf[40];
    if (!isfinite(v)) {
        cli_text_put(t, "null", 4);
        return;
    }
    /* integers below 1e15 print as themselves under %.17g */
    if (v == trunc(v) && fabs(v) < 1e15 && (v != 0 || !signbit(v))) {
        text_integer(t, (long long)v);
        cli_text_put(t, ".0", 2);
        return;
    }
    int n = snprintf(buf, sizeof buf, "%.17g", v);
    char *e = strchr(buf, 'e');
    if (e) {
        char *digits = e + 1 + (e[1] == '-' || e[1] == '+'), *from = digits;
        if (e[1] == '+') digits = e + 1;
        while (*from == '0' && from[1]) from++;
        memmove(digits, from, strlen(from) + 1);
        n = (int)strlen(buf);
    } else if (!strchr(buf, '.')) {
        memcpy(buf + n, ".0", 3);
        n += 2;
    }
    cli_text_put(t, buf, (size_t)n);
}

void cli_text_columns(cli_text *t, const cat_row *row, const cat_column *const *cols,
                      size_t ncols)
{
    size_t nall;
    const cat_column *all = cat_columns(&nall);
    if (!cols) ncols = nall;
    cli_text_put(t, "{", 1);
    for (size_t i = 0; i < ncols; i++) {
        const cat_column *col = cols ? cols[i] : &all[i];
        const char *p = (const char *)row + col->offset;
        if (i) cli_text_put(t, ",", 1);
        text_string(t, col->name);
        cli_text_put(t, ":", 1);
        int32_t i32;
        int64_t i64;
        switch (col->type) {
        case CAT_COL_STRING: text_string(t, p); break;
        case CAT_COL_INT:
            memcpy(&i32, p, sizeof i32);
            text_integer(t, i32);
            break;
        case CAT_COL_INT64:
            memcpy(&i64, p, sizeof i64);
            text_integer(t, i64);
            break;
        case CAT_COL_DOUBLE: text_real(t, cat_row_number(row, col)); break;
        }
    }
    cli_text_put(t, "}", 1);
}

json_t *cli_columns_json(const cat_row *row, const cat_column *const *cols, size_t ncols)
{
    cli_text t = {0};
    cli_text_columns(&t, row, cols, ncols);
    json_t *o = t.failed ? NULL : json_loads(t.s, 0, NULL);
    free(t.s);
    return o;
}

json_t *cli_row_json(const cat_row *row) { return cli_columns_json(row, NULL, 0); }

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
