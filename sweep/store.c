/* The store of finished runs: the directory <output>.parts holds one small
 * catalogue per finished run, <run_id>.h5, each written under a temporary
 * name and renamed, and sweep.json, the config the runs belong to; a run
 * stopped by a signal leaves its checkpoint, <run_id>.run.h5 (an interrupted
 * run file, docs/runfile.md), which the next start continues. The
 * catalogue <output> is only ever built from the parts, under a temporary name
 * renamed over it, in config order: killing the sweep at any moment loses at
 * most the runs in flight, and the catalogue's records do not depend on how
 * many ranks ran them or in what order. */
#include "sweep.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define PATH_LEN (FIL_PATH_MAX + 64)
#define STAMP "sweep.json"
#define CHECKPOINT ".run.h5"

struct swp_store {
    const swp_config *cfg;
    char started_by[128];       /* code version that wrote the stamp */
    int lock_fd;                /* holds the directory's lock while open */
    char dir[FIL_PATH_MAX - 8]; /* the config keeps output 17 shorter than FIL_PATH_MAX */
    unsigned char *have;
    size_t count;
};

int swp_store_has(const swp_store *st, size_t i) { return st->have[i]; }
const char *swp_store_started_by(const swp_store *st) { return st->started_by; }
size_t swp_store_count(const swp_store *st) { return st->count; }

static void part_path(const swp_store *st, size_t i, const char *suffix, char *out)
{
    snprintf(out, PATH_LEN, "%s/%s.h5%s", st->dir, st->cfg->runs[i].id, suffix);
}

static void checkpoint_path(const swp_store *st, size_t i, const char *suffix, char *out)
{
    snprintf(out, PATH_LEN, "%s/%s" CHECKPOINT "%s", st->dir, st->cfg->runs[i].id, suffix);
}

/* mkdir -p of the directories above `path` (the catalogue's folder). */
static int make_parents(const char *path, swp_error *err)
{
    char buf[PATH_LEN];
    snprintf(buf, sizeof buf, "%s", path);
    for (char *p = buf + 1; (p = strchr(p, '/')); p++) {
        *p = '\0';
        if (mkdir(buf, 0777) && errno != EEXIST)
            return swp_error_set(err, SWP_EIO, "%s: cannot create (%s)", buf, strerror(errno));
        *p = '/';
    }
    return SWP_OK;
}

/* ------------------------------------------------------------ stamp */

static int write_stamp(const swp_store *st, swp_error *err)
{
    char path[PATH_LEN], tmp[PATH_LEN + 8];
    snprintf(path, sizeof path, "%s/%s", st->dir, STAMP);
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    json_t *o = json_pack("{ss ss}", "config", st->cfg->raw, "code_version", fil_version());
    int bad = !o || json_dump_file(o, tmp, JSON_INDENT(1)) || rename(tmp, path);
    json_decref(o);
    if (bad) return swp_error_set(err, SWP_EIO, "%s: cannot write (%s)", path, strerror(errno));
    return SWP_OK;
}

/* The identity of the stamped config (malloc'ed), or NULL when there is
 * none; notes the code version that started the sweep. */
static char *read_stamp(swp_store *st)
{
    char path[PATH_LEN];
    snprintf(path, sizeof path, "%s/%s", st->dir, STAMP);
    json_t *o = json_load_file(path, 0, NULL);
    const char *text = json_string_value(json_object_get(o, "config"));
    const char *version = json_string_value(json_object_get(o, "code_version"));
    char *id = text ? swp_config_identity(text) : NULL;
    snprintf(st->started_by, sizeof st->started_by, "%s", version ? version : "");
    json_decref(o);
    return id;
}

/* Calls fn on each entry of the parts directory. */
static int each_entry(const swp_store *st, void (*fn)(const swp_store *, const char *, size_t *),
                      size_t *acc, swp_error *err)
{
    DIR *d = opendir(st->dir);
    if (!d) return swp_error_set(err, SWP_EIO, "%s: cannot read (%s)", st->dir, strerror(errno));
    struct dirent *e;
    while ((e = readdir(d))) fn(st, e->d_name, acc);
    closedir(d);
    return SWP_OK;
}

static int ends_with(const char *s, const char *tail)
{
    size_t n = strlen(s), m = strlen(tail);
    return n > m && !strcmp(s + n - m, tail);
}

static void count_one(const swp_store *st, const char *name, size_t *acc)
{
    (void)st;
    *acc += ends_with(name, ".h5") && !ends_with(name, CHECKPOINT);
}

static void remove_one(const swp_store *st, const char *name, size_t *acc)
{
    if (!ends_with(name, ".tmp")) return;
    char path[PATH_LEN + 256];
    snprintf(path, sizeof path, "%s/%s", st->dir, name);
    *acc += remove(path) == 0;
}

static int count_parts(const swp_store *st, size_t *parts, swp_error *err)
{
    *parts = 0;
    return each_entry(st, count_one, parts, err);
}

/* What a killed sweep left half-written. */
static int remove_partial(const swp_store *st, swp_error *err)
{
    size_t removed = 0;
    return each_entry(st, remove_one, &removed, err);
}

/* ------------------------------------------------------------- parts */

int swp_store_put(swp_store *st, size_t i, const swp_record *rec, swp_error *err)
{
    const swp_run *run = &st->cfg->runs[i];
    if (strcmp(rec->run.row.run_id, run->id))
        return swp_error_set(err, SWP_EFAIL, "run %zu: record of run_id %s, expected %s", i,
                             rec->run.row.run_id, run->id);
    char tmp[PATH_LEN], path[PATH_LEN];
    part_path(st, i, ".tmp", tmp);
    part_path(st, i, "", path);
    /* the part's config is the sweep's, as the catalogue's; its run_info is
     * its own scene and why it stopped: the table of runs has no column for
     * the reason */
    json_t *info = json_pack("{sI ss ss sO}", "index", (json_int_t)i, "label", run->label,
                             "reason", rec->reason, "scene", run->scene);
    char *text = info ? json_dumps(info, JSON_SORT_KEYS | JSON_COMPACT | JSON_REAL_PRECISION(17))
                      : NULL;
    json_decref(info);
    if (!text) return swp_error_set(err, SWP_ENOMEM, "run %zu: out of memory", i);
    cat_catalogue *cat = NULL;
    cat_error cerr = {0};
    int rc = cat_create(tmp, fil_version(), st->cfg->raw, 1, &cat, &cerr);
    if (!rc) rc = cat_set_run_info(cat, text, &cerr);
    free(text);
    if (!rc) rc = cat_append(cat, &rec->run, &cerr);
    if (cat && cat_close(cat, rc ? NULL : &cerr) && !rc) rc = cerr.code ? cerr.code : CAT_EIO;
    if (rc) {
        remove(tmp);
        return swp_error_set(err, SWP_EIO, "run %zu: cannot write its part: %s", i, cerr.msg);
    }
    if (rename(tmp, path))
        return swp_error_set(err, SWP_EIO, "%s: cannot rename to %s (%s)", tmp, path,
                             strerror(errno));
    if (!st->have[i]) st->count++;
    st->have[i] = 1;
    /* the run is done: its checkpoint, if it had one, is spent */
    checkpoint_path(st, i, "", path);
    remove(path);
    return SWP_OK;
}

int swp_store_put_checkpoint(swp_store *st, size_t i, const void *image, size_t len,
                             swp_error *err)
{
    char tmp[PATH_LEN], path[PATH_LEN];
    checkpoint_path(st, i, ".tmp", tmp);
    checkpoint_path(st, i, "", path);
    FILE *f = fopen(tmp, "wb");
    int bad = !f || fwrite(image, 1, len, f) != len;
    if (f && fclose(f)) bad = 1;
    if (bad || rename(tmp, path)) {
        int e = errno;
        remove(tmp);
        return swp_error_set(err, SWP_EIO, "%s: cannot write the checkpoint (%s)", path,
                             strerror(e));
    }
    return SWP_OK;
}

int swp_store_get_checkpoint(const swp_store *st, size_t i, void **image, size_t *len,
                             swp_error *err)
{
    char path[PATH_LEN];
    checkpoint_path(st, i, "", path);
    *image = NULL;
    *len = 0;
    FILE *f = fopen(path, "rb");
    if (!f) return errno == ENOENT ? SWP_OK
                                   : swp_error_set(err, SWP_EIO, "%s: cannot read (%s)", path,
                                                   strerror(errno));
    long n = fseek(f, 0, SEEK_END) ? -1 : ftell(f);
    void *buf = n > 0 ? malloc((size_t)n) : NULL;
    int bad = !buf || fseek(f, 0, SEEK_SET) || fread(buf, 1, (size_t)n, f) != (size_t)n;
    fclose(f);
    if (bad) {
        free(buf);
        return swp_error_set(err, n > 0 && !buf ? SWP_ENOMEM : SWP_EIO,
                             "%s: cannot read the checkpoint", path);
    }
    *image = buf;
    *len = (size_t)n;
    return SWP_OK;
}

/* Part i, open, and its run's record: a part that is not a catalogue with
 * that run is refused with its reason, as bad input (exit 2) unless it
 * could not be read for another cause. */
static int read_part(const swp_store *st, size_t i, cat_catalogue **part, cat_run *run,
                     swp_error *err)
{
    char path[PATH_LEN];
    part_path(st, i, "", path);
    cat_error cerr = {0};
    memset(run, 0, sizeof *run);
    *part = NULL;
    int rc = cat_open(path, 0, part, &cerr);
    if (!rc) rc = cat_read_run(*part, st->cfg->runs[i].id, run, &cerr);
    if (!rc) return SWP_OK;
    cat_close(*part, NULL);
    *part = NULL;
    return swp_error_set(err, rc, "run %zu: its part: %s (remove %s to run it again)", i,
                         cerr.msg, path);
}

/* Run i's part, or else its checkpoint, read now: one that cannot be read
 * is refused before any run, not at the first rebuild of the catalogue nor
 * by the run that would record it failed and remove it. */
static int check_run_files(const swp_store *st, size_t i, swp_error *err)
{
    char path[PATH_LEN];
    if (st->have[i]) {
        cat_catalogue *part;
        cat_run run;
        int rc = read_part(st, i, &part, &run, err);
        if (!rc) {
            cat_run_free(&run);
            cat_close(part, NULL);
        }
        return rc;
    }
    checkpoint_path(st, i, "", path);
    if (access(path, F_OK)) return SWP_OK;
    fil_checkpoint *ck = NULL;
    fil_error ferr = {0};
    int rc = swp_checkpoint_load(&st->cfg->runs[i], path, NULL, 0, &ck, &ferr);
    fil_checkpoint_free(ck);
    if (!rc) return SWP_OK;
    return swp_error_set(err, rc, "run %zu: %s (remove %s to start the run again)", i, ferr.msg,
                         path);
}

/* Run index by run id, for adopting a catalogue's records. */
struct by_id {
    const char *id;
    size_t i;
};

static int cmp_id(const void *a, const void *b)
{
    return strcmp(((const struct by_id *)a)->id, ((const struct by_id *)b)->id);
}

/* Records of `cat` that belong to runs of this config and have no part become
 * parts: the catalogue of a finished sweep whose parts were deleted resumes
 * without running anything again. */
static int adopt(swp_store *st, cat_catalogue *cat, swp_error *err)
{
    const swp_config *cfg = st->cfg;
    cat_row *rows = NULL;
    size_t nrows = 0;
    cat_error cerr = {0};
    if (cat_read_table(cat, &rows, &nrows, &cerr))
        return swp_error_set(err, cerr.code, "%s: %s", cfg->output, cerr.msg);
    struct by_id *ids = malloc((cfg->n + 1) * sizeof *ids);
    int rc = ids ? SWP_OK : swp_error_set(err, SWP_ENOMEM, "out of memory");
    for (size_t i = 0; ids && i < cfg->n; i++) ids[i] = (struct by_id){cfg->runs[i].id, i};
    if (ids) qsort(ids, cfg->n, sizeof *ids, cmp_id);
    for (size_t k = 0; !rc && k < nrows; k++) {
        struct by_id key = {rows[k].run_id, 0};
        const struct by_id *hit = bsearch(&key, ids, cfg->n, sizeof *ids, cmp_id);
        if (!hit || st->have[hit->i]) continue;
        swp_record rec;
        memset(&rec, 0, sizeof rec);
        if (cat_read_run(cat, rows[k].run_id, &rec.run, &cerr)) {
            rc = swp_error_set(err, cerr.code, "%s: %s", cfg->output, cerr.msg);
            break;
        }
        rc = swp_store_put(st, hit->i, &rec, err);
        swp_record_free(&rec);
    }
    free(ids);
    free(rows);
    return rc;
}

/* The existing catalogue at cfg->output, when there is one: ours (the same
 * config: *adoptable is left open for adopt) or another's or not a catalogue
 * at all (both refused unless force). */
static int check_output(const swp_store *st, int force, cat_catalogue **adoptable,
                        swp_error *err)
{
    const char *out = st->cfg->output;
    *adoptable = NULL;
    if (access(out, F_OK)) return SWP_OK;
    cat_catalogue *cat = NULL;
    cat_error cerr = {0};
    if (cat_open(out, 0, &cat, &cerr)) {
        if (force) return SWP_OK;
        return swp_error_set(err, SWP_EINVAL,
                             "%s: exists and is not a readable catalogue (%s); --force replaces it",
                             out, cerr.msg);
    }
    char *id = swp_config_identity(cat_config(cat));
    int other = !id || strcmp(id, st->cfg->text);
    free(id);
    if (other && !force) {
        cat_close(cat, NULL);
        return swp_error_set(err, SWP_EINVAL,
                             "%s: a catalogue of a different config; --force replaces it, keeping "
                             "the runs the two configs share", out);
    }
    /* run ids name complete scenes, so a shared id is the same run */
    *adoptable = cat;
    return SWP_OK;
}

/* One sweep at a time per directory: a second would run the same runs again
 * and both would rename over the catalogue. The kernel drops the lock when
 * the process dies, kill -9 included, but the ranks of a killed sweep take a
 * moment to exit (measured: a second or two after mpirun is killed), so a
 * held lock is tried again for LOCK_WAIT_S before the start is refused. The
 * holder writes "pid P on host H" into the lock file, which the refusal
 * quotes. */
#define LOCK_WAIT_S 5.0
#define LOCK_RETRY_S 0.1

static void sleep_s(double s)
{
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

static int take_lock(swp_store *st, swp_error *err)
{
    char path[PATH_LEN];
    snprintf(path, sizeof path, "%s/lock", st->dir);
    st->lock_fd = open(path, O_RDWR | O_CREAT, 0666);
    if (st->lock_fd < 0)
        return swp_error_set(err, SWP_EIO, "%s: cannot open (%s)", path, strerror(errno));
    struct flock fl = {.l_type = F_WRLCK, .l_whence = SEEK_SET};
    int rc;
    for (double waited = 0; (rc = fcntl(st->lock_fd, F_SETLK, &fl)) != 0 && waited < LOCK_WAIT_S;
         waited += LOCK_RETRY_S) {
        if (errno != EACCES && errno != EAGAIN) break;
        sleep_s(LOCK_RETRY_S);
    }
    if (rc == 0) {
        char holder[320], host[256] = "?";
        gethostname(host, sizeof host - 1);
        int n = snprintf(holder, sizeof holder, "pid %ld on host %s\n", (long)getpid(), host);
        /* the note is for people; the lock works without it */
        ssize_t w = ftruncate(st->lock_fd, 0) == 0 ? pwrite(st->lock_fd, holder, (size_t)n, 0) : -1;
        (void)w;
        return SWP_OK;
    }
    if (errno != EACCES && errno != EAGAIN)
        return swp_error_set(err, SWP_EIO, "%s: cannot lock (%s)", path, strerror(errno));
    char holder[320] = "";
    ssize_t got = pread(st->lock_fd, holder, sizeof holder - 1, 0);
    holder[got > 0 ? got : 0] = '\0';
    holder[strcspn(holder, "\n")] = '\0';
    struct flock who = {.l_type = F_WRLCK, .l_whence = SEEK_SET};
    if (!holder[0] && fcntl(st->lock_fd, F_GETLK, &who) == 0 && who.l_type != F_UNLCK)
        snprintf(holder, sizeof holder, "pid %ld", (long)who.l_pid);
    return swp_error_set(err, SWP_EINVAL,
                         "%s: another sweep is running on it (%s), still after %.0f s; wait "
                         "for it or stop it",
                         st->dir, holder[0] ? holder : "its process unknown", LOCK_WAIT_S);
}

/* A parts directory stamped with another config, or parts without a stamp;
 * *stamp_ok when the stamp is this config's and may stay. */
static int check_dir(swp_store *st, int force, int *exists, int *stamp_ok, swp_error *err)
{
    *stamp_ok = 0;
    struct stat sb;
    *exists = stat(st->dir, &sb) == 0;
    if (!*exists) return SWP_OK;
    if (!S_ISDIR(sb.st_mode))
        return swp_error_set(err, SWP_EINVAL, "%s: exists and is not a directory", st->dir);
    char *stamped = read_stamp(st);
    size_t parts = 0;
    int rc = stamped ? SWP_OK : count_parts(st, &parts, err);
    int other = stamped ? strcmp(stamped, st->cfg->text) != 0 : parts > 0;
    *stamp_ok = stamped && !other;
    free(stamped);
    if (!rc && other && !force)
        rc = swp_error_set(err, SWP_EINVAL,
                           "%s: holds the runs of a different config (see its %s); --force "
                           "reuses the runs the two configs share",
                           st->dir, STAMP);
    return rc;
}

int swp_store_open(const swp_config *cfg, int force, swp_store **out, swp_error *err)
{
    *out = NULL;
    swp_store *st = calloc(1, sizeof *st);
    if (!st || !(st->have = calloc(cfg->n + 1, 1))) {
        free(st);
        return swp_error_set(err, SWP_ENOMEM, "out of memory");
    }
    st->cfg = cfg;
    st->lock_fd = -1;
    snprintf(st->dir, sizeof st->dir, "%.1000s.parts", cfg->output);
    /* every refusal comes before the first write */
    int exists = 0, stamp_ok = 0;
    cat_catalogue *old = NULL;
    int rc = check_dir(st, force, &exists, &stamp_ok, err);
    if (!rc) rc = check_output(st, force, &old, err);
    if (!rc && !exists && !(rc = make_parents(st->dir, err)) && mkdir(st->dir, 0777) &&
        errno != EEXIST)
        rc = swp_error_set(err, SWP_EIO, "%s: cannot create (%s)", st->dir, strerror(errno));
    if (!rc) rc = take_lock(st, err);
    if (!rc && !stamp_ok) {
        rc = write_stamp(st, err);
        snprintf(st->started_by, sizeof st->started_by, "%s", fil_version());
    }
    if (!rc) rc = remove_partial(st, err);
    for (size_t i = 0; !rc && i < cfg->n; i++) {
        char path[PATH_LEN];
        part_path(st, i, "", path);
        st->have[i] = access(path, F_OK) == 0;
        st->count += st->have[i];
        rc = check_run_files(st, i, err);
    }
    if (!rc && old) rc = adopt(st, old, err);
    cat_close(old, NULL);
    if (rc) {
        swp_store_close(st);
        return rc;
    }
    *out = st;
    return SWP_OK;
}

void swp_store_close(swp_store *st)
{
    if (!st) return;
    if (st->lock_fd >= 0) close(st->lock_fd);
    free(st->have);
    free(st);
}

/* ----------------------------------------------------------- catalogue */

/* Copies part i into `cat`, counts it, and reports a failure's reason. */
static int copy_part(const swp_store *st, size_t i, cat_catalogue *cat, swp_summary *sum,
                     void (*note)(size_t, const char *, const char *, void *), void *ctx,
                     swp_error *err)
{
    cat_catalogue *part;
    cat_run run;
    int rc = read_part(st, i, &part, &run, err);
    if (rc) return rc;
    cat_error cerr = {0};
    rc = cat_append(cat, &run, &cerr);
    if (!rc) {
        /* cat_append took the row, so its status is one of the catalogue's */
        int s = cat_status_from_name(run.row.status), c = cat_class_from_name(run.row.class_name);
        sum->status[s]++;
        sum->cls[c < 0 ? CAT_NCLASSES : c]++;
        sum->finished++;
        if (note && (s == CAT_STATUS_DIVERGED || s == CAT_STATUS_FAILED)) {
            const char *text = cat_run_info(part);
            json_t *info = text ? json_loads(text, 0, NULL) : NULL;
            const char *why = json_string_value(json_object_get(info, "reason"));
            note(i, run.row.status, why ? why : "", ctx);
            json_decref(info);
        }
    }
    cat_run_free(&run);
    cat_close(part, NULL);
    if (rc) return swp_error_set(err, SWP_EIO, "run %zu: %s", i, cerr.msg);
    return SWP_OK;
}

int swp_store_build(swp_store *st, swp_summary *sum,
                    void (*note)(size_t i, const char *status, const char *reason, void *ctx),
                    void *ctx, swp_error *err)
{
    const swp_config *cfg = st->cfg;
    swp_summary local;
    if (!sum) sum = &local;
    memset(sum, 0, sizeof *sum);
    sum->total = cfg->n;
    char tmp[PATH_LEN];
    snprintf(tmp, sizeof tmp, "%s.tmp", cfg->output);
    cat_catalogue *cat = NULL;
    cat_error cerr = {0};
    if (cat_create(tmp, fil_version(), cfg->raw, 1, &cat, &cerr))
        return swp_error_set(err, cerr.code == CAT_EINVAL ? SWP_EINVAL : SWP_EIO, "%s: %s",
                             cfg->output, cerr.msg);
    int rc = SWP_OK;
    for (size_t i = 0; !rc && i < cfg->n; i++)
        if (st->have[i]) rc = copy_part(st, i, cat, sum, note, ctx, err);
    if (cat_close(cat, &cerr) && !rc) rc = swp_error_set(err, SWP_EIO, "%s", cerr.msg);
    if (!rc && rename(tmp, cfg->output))
        rc = swp_error_set(err, SWP_EIO, "%s: cannot rename to %s (%s)", tmp, cfg->output,
                           strerror(errno));
    if (rc) remove(tmp);
    return rc;
}
