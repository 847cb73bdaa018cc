/* --where expressions: a recursive-descent parser into a small tree,
 * type-checked against the columns when parsed, evaluated per row.
 *   expr    := and ('||' and)*
 *   and     := unary ('&&' unary)*
 *   unary   := '!' unary | '(' expr ')' | operand CMP operand
 *   operand := column | number | "string"                              */
#include "cat.h"

#include <ctype.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

enum node_kind { N_OR, N_AND, N_NOT, N_CMP };
enum cmp_op { OP_EQ, OP_NE, OP_LT, OP_LE, OP_GT, OP_GE };
enum operand_kind { O_COLUMN, O_NUMBER, O_STRING };

typedef struct operand {
    enum operand_kind kind;
    const cat_column *col;
    double num;
    char *str;
} operand;

typedef struct node {
    enum node_kind kind;
    struct node *a, *b;  /* children of N_OR, N_AND (a, b) and N_NOT (a) */
    enum cmp_op op;
    operand l, r;        /* of N_CMP */
} node;

struct cat_where {
    node *root;
};

typedef struct parser {
    const char *text, *p;
    cat_error *err;
    int rc;
} parser;

static void node_free(node *n)
{
    if (!n) return;
    node_free(n->a);
    node_free(n->b);
    free(n->l.str);
    free(n->r.str);
    free(n);
}

static int pos(const parser *ps) { return (int)(ps->p - ps->text) + 1; }

static void skip(parser *ps)
{
    while (isspace((unsigned char)*ps->p)) ps->p++;
}

/* Records the first error only: later ones are consequences. */
static node *fail(parser *ps, int at, const char *what)
{
    if (!ps->rc) {
        ps->rc = CAT_EINVAL;
        if (*ps->text && at <= (int)strlen(ps->text))
            cat_error_set(ps->err, CAT_EINVAL, "--where: syntax error at position %d: %s (near '%.12s')",
                          at, what, ps->text + at - 1);
        else
            cat_error_set(ps->err, CAT_EINVAL, "--where: syntax error at position %d: %s", at, what);
    }
    return NULL;
}

static int accept(parser *ps, const char *tok)
{
    skip(ps);
    size_t n = strlen(tok);
    if (strncmp(ps->p, tok, n)) return 0;
    ps->p += n;
    return 1;
}

static int parse_operand(parser *ps, operand *o)
{
    skip(ps);
    int at = pos(ps);
    const char *p = ps->p;
    if (isalpha((unsigned char)*p) || *p == '_') {
        const char *q = p;
        while (isalnum((unsigned char)*q) || *q == '_') q++;
        char name[64];
        size_t n = (size_t)(q - p) < sizeof name - 1 ? (size_t)(q - p) : sizeof name - 1;
        memcpy(name, p, n);
        name[n] = '\0';
        o->kind = O_COLUMN;
        o->col = cat_column_find(name);
        if (!o->col) {
            ps->rc = cat_error_set(ps->err, CAT_EINVAL,
                                   "--where: unknown column '%s' at position %d (see catalogue "
                                   "query --help for the columns)", name, at);
            return -1;
        }
        ps->p = q;
        return 0;
    }
    if (*p == '"') {
        size_t cap = strlen(p), n = 0;
        char *s = malloc(cap + 1);
        if (!s) return fail(ps, at, "out of memory"), -1;
        for (p++; *p && *p != '"'; p++) {
            if (*p == '\\' && (p[1] == '"' || p[1] == '\\')) p++;
            s[n++] = *p;
        }
        s[n] = '\0';
        if (*p != '"') {
            free(s);
            return fail(ps, at, "unterminated string"), -1;
        }
        o->kind = O_STRING;
        o->str = s;
        ps->p = p + 1;
        return 0;
    }
    char *end;
    double v = strtod(p, &end);
    if (end == p || !(isdigit((unsigned char)*p) || *p == '-' || *p == '+' || *p == '.'))
        return fail(ps, at, "expected a column, a number or a \"string\""), -1;
    o->kind = O_NUMBER;
    o->num = v;
    ps->p = end;
    return 0;
}

static int is_string(const operand *o)
{
    return o->kind == O_STRING || (o->kind == O_COLUMN && o->col->type == CAT_COL_STRING);
}

static node *parse_or(parser *ps);

static node *parse_comparison(parser *ps)
{
    node *n = calloc(1, sizeof *n);
    if (!n) return fail(ps, pos(ps), "out of memory");
    n->kind = N_CMP;
    int at = (skip(ps), pos(ps));
    static const struct { const char *tok; enum cmp_op op; } ops[] = {
        {"==", OP_EQ}, {"!=", OP_NE}, {"<=", OP_LE}, {">=", OP_GE}, {"<", OP_LT}, {">", OP_GT}};
    if (parse_operand(ps, &n->l)) goto bad;
    int found = 0;
    skip(ps);
    int opat = pos(ps);
    for (size_t i = 0; !found && i < sizeof ops / sizeof ops[0]; i++)
        if (accept(ps, ops[i].tok)) {
            n->op = ops[i].op;
            found = 1;
        }
    if (!found) {
        fail(ps, opat, "expected a comparison (== != < <= > >=)");
        goto bad;
    }
    if (parse_operand(ps, &n->r)) goto bad;
    if (is_string(&n->l) != is_string(&n->r)) {
        ps->rc = cat_error_set(ps->err, CAT_EINVAL,
                               "--where: type mismatch at position %d: a string compared with a "
                               "number (quote strings: class == \"loop\")", at);
        goto bad;
    }
    return n;
bad:
    node_free(n);
    return NULL;
}

static node *parse_unary(parser *ps)
{
    skip(ps);
    if (*ps->p == '!' && ps->p[1] != '=') {
        ps->p++;
        node *a = parse_unary(ps);
        if (!a) return NULL;
        node *n = calloc(1, sizeof *n);
        if (!n) return node_free(a), fail(ps, pos(ps), "out of memory");
        n->kind = N_NOT;
        n->a = a;
        return n;
    }
    if (accept(ps, "(")) {
        node *n = parse_or(ps);
        if (n && !accept(ps, ")")) {
            node_free(n);
            return fail(ps, pos(ps), "expected ')'");
        }
        return n;
    }
    return parse_comparison(ps);
}

static node *binary(parser *ps, enum node_kind kind, const char *tok, node *(*next)(parser *))
{
    node *a = next(ps);
    while (a && accept(ps, tok)) {
        node *b = next(ps), *n = b ? calloc(1, sizeof *n) : NULL;
        if (!n) {
            node_free(a);
            node_free(b);
            return b ? fail(ps, pos(ps), "out of memory") : NULL;
        }
        n->kind = kind;
        n->a = a;
        n->b = b;
        a = n;
    }
    return a;
}

static node *parse_and(parser *ps) { return binary(ps, N_AND, "&&", parse_unary); }
static node *parse_or(parser *ps) { return binary(ps, N_OR, "||", parse_and); }

int cat_where_parse(const char *text, cat_where **out, cat_error *err)
{
    parser ps = {text, text, err, CAT_OK};
    *out = NULL;
    node *root = parse_or(&ps);
    skip(&ps);
    if (root && *ps.p) {
        node_free(root);
        root = fail(&ps, pos(&ps), "unexpected text after the expression");
    }
    if (!root) return ps.rc ? ps.rc : cat_error_set(err, CAT_EINVAL, "--where: empty expression");
    cat_where *w = malloc(sizeof *w);
    if (!w) {
        node_free(root);
        return cat_error_set(err, CAT_ENOMEM, "out of memory");
    }
    w->root = root;
    *out = w;
    return CAT_OK;
}

void cat_where_free(cat_where *where)
{
    if (!where) return;
    node_free(where->root);
    free(where);
}

static int compare(enum cmp_op op, int c)
{
    switch (op) {
    case OP_EQ: return c == 0;
    case OP_NE: return c != 0;
    case OP_LT: return c < 0;
    case OP_LE: return c <= 0;
    case OP_GT: return c > 0;
    case OP_GE: return c >= 0;
    }
    return 0;
}

static int eval(const node *n, const cat_row *row)
{
    switch (n->kind) {
    case N_OR: return eval(n->a, row) || eval(n->b, row);
    case N_AND: return eval(n->a, row) && eval(n->b, row);
    case N_NOT: return !eval(n->a, row);
    case N_CMP: break;
    }
    if (is_string(&n->l)) {
        const char *l = n->l.kind == O_COLUMN ? cat_row_string(row, n->l.col) : n->l.str;
        const char *r = n->r.kind == O_COLUMN ? cat_row_string(row, n->r.col) : n->r.str;
        return compare(n->op, strcmp(l, r));
    }
    double l = n->l.kind == O_COLUMN ? cat_row_number(row, n->l.col) : n->l.num;
    double r = n->r.kind == O_COLUMN ? cat_row_number(row, n->r.col) : n->r.num;
    /* NaN (a failed run's energy) satisfies only != */
    if (isnan(l) || isnan(r)) return n->op == OP_NE;
    return compare(n->op, (l > r) - (l < r));
}

int cat_where_match(const cat_where *where, const cat_row *row) { return eval(where->root, row); }
