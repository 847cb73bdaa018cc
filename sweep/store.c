/* The store of finished runs: the directory <output>.parts holds
 * records.log, every finished run's record appended one after another,
 * each framed by its length and a checksum, and sweep.json, the config the
 * runs belong to; a run stopped by a signal leaves its checkpoint,
 * <run_id>.run.h5 (an interrupted run file, docs/runfile.md), which the
 * next start continues. Only rank 0 writes, so a sweep has one log however
 * many ranks it has. A kill -9 can tear only the last record, which the
 * next start finds by its length or checksum, cuts off and runs again. The
 * catalogue <output> is only ever built from the log, under a temporary
 * name renamed over it, in config order: killing the sweep at any moment
 * loses at most the runs in flight, and the catalogue's records do not
 * depend on how many ranks ran them or in what order. */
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
#define LOG "records.log"
#define CHECKPOINT ".run.h5"

/* The log: a header, then frames of a record's byte image
 * (swp_record_pack). The image is the build's own layout, which the header
 * names (swp_record_layout): a log is read back by builds of that layout. */
#define LOG_MAGIC "swplog01"
#define FRAME_TAG 0x31636572706c7773u /* "swplrec1" */

struct log_header {
    char magic[8];
    uint64_t layout;
};

struct frame {
    uint64_t tag, len, sum; /* sum: 64-bit FNV-1a of the image */
};

struct swp_store {
    const swp_config *cfg;
    char started_by[128];       /* code version that wrote the stamp */
    int lock_fd;                /* holds the directory's lock while open */
    int log_fd;
    uint64_t end;               /* the log's length */
    uint64_t dropped;           /* bytes of a torn last record cut off at the start */
    char dir[FIL_PATH_MAX - 8]; /* the config keeps output 17 shorter than FIL_PATH_MAX */
    uint64_t *at;               /* run i's frame in the log, 0 for none */
    size_t count;
};

int swp_store_has(const swp_store *st, size_t i) { return st->at[i] != 0; }
const char *swp_store_started_by(const swp_store *st) { return st->started_by; }
size_t swp_store_count(const swp_store *st) { return st->count; }
uint64_t swp_store_dropped(const swp_store *st) { return st->dropped; }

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

/* A part of the layout before the log: one small catalogue per run. */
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

/* ------------------------------------------------------------- the log */

static uint64_t fnv1a(const void *data, size_t len)
{
    const unsigned char *p = data;
    uint64_t h = 0xcbf29ce484222325u;
    for (size_t k = 0; k < len; k++) h = (h ^ p[k]) * 0x100000001b3u;
    return h;
}

static int write_all(int fd, const void *buf, size_t len)
{
    const char *p = buf;
    while (len) {
        ssize_t w = write(fd, p, len);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) return -1;
        p += w;
        len -= (size_t)w;
    }
    return 0;
}

static int read_at(int fd, void *buf, size_t len, uint64_t at)
{
    char *p = buf;
    while (len) {
        ssize_t r = pread(fd, p, len, (off_t)at);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) return -1;
        p += r;
        len -= (size_t)r;
        at += (uint64_t)r;
    }
    return 0;
}

/* A run's record without its arrays, for a summary-only sweep, or with
 * its final shape's alone, for a final-only one. */
static cat_run trimmed(const cat_run *run, int final_only)
{
    cat_run r;
    memset(&r, 0, sizeof r);
    r.row = run->row;
    if (final_only) {
        r.n = run->n;
        r.x = run->x;
        r.y = run->y;
        r.curvature = run->curvature;
        r.nbands = run->nbands;
        r.bands = run->bands;
    }
    return r;
}

int swp_store_put(swp_store *st, size_t i, const swp_record *rec, swp_error *err)
{
    const swp_run *run = &st->cfg->runs[i];
    if (strcmp(rec->run.row.run_id, run->id))
        return swp_error_set(err, SWP_EFAIL, "run %zu: record of run_id %s, expected %s", i,
                             rec->run.row.run_id, run->id);
    swp_record bare;
    if (st->cfg->summary_only || st->cfg->final_only) {
        bare.run = trimmed(&rec->run, st->cfg->final_only);
        memcpy(bare.reason, rec->reason, sizeof bare.reason);
        rec = &bare;
    }
    char *image = NULL;
    size_t len = 0;
    int rc = swp_record_pack(rec, &image, &len, err);
    if (rc) return rc;
    /* one write of frame and image: a kill leaves a prefix of it */
    char *buf = malloc(sizeof(struct frame) + len);
    if (!buf) {
        free(image);
        return swp_error_set(err, SWP_ENOMEM, "run %zu: out of memory", i);
    }
    struct frame fr = {FRAME_TAG, len, fnv1a(image, len)};
    memcpy(buf, &fr, sizeof fr);
    memcpy(buf + sizeof fr, image, len);
    free(image);
    rc = write_all(st->log_fd, buf, sizeof fr + len);
    free(buf);
    if (rc) {
        int e = errno;
        /* what was written of it would be a torn record in the middle */
        if (ftruncate(st->log_fd, (off_t)st->end)) e = errno;
        return swp_error_set(err, SWP_EIO, "%s/" LOG ": cannot append run %zu's record (%s)",
                             st->dir, i, strerror(e));
    }
    if (!st->at[i]) st->count++;
    st->at[i] = st->end;
    st->end += sizeof fr + len;
    /* the run is done: its checkpoint, if it had one, is spent */
    char path[PATH_LEN];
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

/* The record of the frame at `at` into rec: 0, 1 when the frame runs past
 * the log's end (torn), -1 when it is whole but not a record, the reason
 * in why. */
static int read_frame(const swp_store *st, uint64_t at, uint64_t size, swp_record *rec,
                      uint64_t *next, char *why, size_t why_len)
{
    struct frame fr;
    if (size - at < sizeof fr) return 1;
    if (read_at(st->log_fd, &fr, sizeof fr, at)) {
        snprintf(why, why_len, "cannot be read (%s)", strerror(errno));
        return -1;
    }
    if (fr.tag != FRAME_TAG) {
        snprintf(why, why_len, "no record begins there");
        return -1;
    }
    if (fr.len > size - at - sizeof fr) return 1;
    char *image = malloc(fr.len + 1);
    if (!image) {
        snprintf(why, why_len, "out of memory for a record of %llu bytes",
                 (unsigned long long)fr.len);
        return -1;
    }
    int rc = read_at(st->log_fd, image, fr.len, at + sizeof fr) ? -1 : 0;
    if (rc) snprintf(why, why_len, "cannot be read (%s)", strerror(errno));
    *next = at + sizeof fr + fr.len;
    if (!rc && fnv1a(image, fr.len) != fr.sum) {
        /* the last frame's checksum: a write cut short by a crash */
        rc = *next == size ? 1 : -1;
        snprintf(why, why_len, "checksum mismatch");
    }
    swp_error e = {0};
    if (!rc && swp_record_unpack(image, fr.len, rec, &e)) {
        snprintf(why, why_len, "%s", e.msg);
        rc = -1;
    }
    free(image);
    return rc;
}

/* Run i's record, read back from the log. */
static int read_record(const swp_store *st, size_t i, swp_record *rec, swp_error *err)
{
    char why[BASE_MSG_MAX];
    uint64_t next;
    int rc = read_frame(st, st->at[i], st->end, rec, &next, why, sizeof why);
    if (!rc) return SWP_OK;
    return swp_error_set(err, SWP_EIO, "%s/" LOG ": run %zu's record at byte %llu: %s", st->dir,
                         i, (unsigned long long)st->at[i], rc > 0 ? "cut short" : why);
}

/* Run index by run id, for the log's records and for adopting a
 * catalogue's. */
struct by_id {
    const char *id;
    size_t i;
};

static int cmp_id(const void *a, const void *b)
{
    return strcmp(((const struct by_id *)a)->id, ((const struct by_id *)b)->id);
}

static struct by_id *index_ids(const swp_config *cfg)
{
    struct by_id *ids = malloc((cfg->n + 1) * sizeof *ids);
    for (size_t i = 0; ids && i < cfg->n; i++) ids[i] = (struct by_id){cfg->runs[i].id, i};
    if (ids) qsort(ids, cfg->n, sizeof *ids, cmp_id);
    return ids;
}

static long long run_of(const swp_config *cfg, const struct by_id *ids, const char *id)
{
    struct by_id key = {id, 0};
    const struct by_id *hit = bsearch(&key, ids, cfg->n, sizeof *ids, cmp_id);
    return hit ? (long long)hit->i : -1;
}

static struct log_header this_header(void)
{
    struct log_header h;
    memset(&h, 0, sizeof h);
    memcpy(h.magic, LOG_MAGIC, sizeof h.magic);
    h.layout = swp_record_layout();
    return h;
}

static int make_log(swp_store *st, swp_error *err)
{
    char path[PATH_LEN];
    snprintf(path, sizeof path, "%s/" LOG, st->dir);
    struct log_header h = this_header();
    st->log_fd = open(path, O_RDWR | O_CREAT | O_TRUNC | O_APPEND, 0666);
    if (st->log_fd < 0 || write_all(st->log_fd, &h, sizeof h))
        return swp_error_set(err, SWP_EIO, "%s: cannot write (%s)", path, strerror(errno));
    st->end = sizeof h;
    return SWP_OK;
}

/* Opens the log when there is one, checks every record, and notes the
 * runs it has; records of runs not in this config (a --force) stay,
 * unused. A torn last record is cut off; any other damage is refused, as
 * bad input, before anything is run or written. Without a log, one is
 * made (make_log) once nothing is left to refuse. */
static int open_log(swp_store *st, swp_error *err)
{
    char path[PATH_LEN];
    snprintf(path, sizeof path, "%s/" LOG, st->dir);
    st->log_fd = open(path, O_RDWR | O_APPEND);
    if (st->log_fd < 0 && errno == ENOENT) return SWP_OK;
    struct stat sb;
    if (st->log_fd < 0 || fstat(st->log_fd, &sb))
        return swp_error_set(err, SWP_EIO, "%s: cannot open (%s)", path, strerror(errno));
    uint64_t size = (uint64_t)sb.st_size;
    struct log_header h, want = this_header();
    if (size < sizeof h) {
        /* killed while its header was written: as if there were none */
        close(st->log_fd);
        st->log_fd = -1;
        return SWP_OK;
    }
    if (read_at(st->log_fd, &h, sizeof h, 0))
        return swp_error_set(err, SWP_EIO, "%s: cannot read (%s)", path, strerror(errno));
    if (memcmp(h.magic, LOG_MAGIC, sizeof h.magic))
        return swp_error_set(err, SWP_EINVAL, "%s: not a sweep's records (remove it to run "
                             "every run again)", path);
    if (h.layout != want.layout)
        return swp_error_set(err, SWP_EINVAL,
                             "%s: records of a build with another record layout (%016llx, this "
                             "build's %016llx; started by %s): finish the sweep with that build, "
                             "or remove %s to adopt the records of the last catalogue built",
                             path, (unsigned long long)h.layout,
                             (unsigned long long)want.layout, st->started_by, st->dir);
    struct by_id *ids = index_ids(st->cfg);
    if (!ids) return swp_error_set(err, SWP_ENOMEM, "out of memory");
    uint64_t at = sizeof h;
    int rc = SWP_OK;
    while (!rc && at < size) {
        swp_record rec;
        uint64_t next = at;
        char why[BASE_MSG_MAX];
        int got = read_frame(st, at, size, &rec, &next, why, sizeof why);
        if (got > 0) break;
        if (got < 0) {
            rc = swp_error_set(err, SWP_EINVAL,
                               "%s: the record at byte %llu: %s (the log is damaged: remove it "
                               "to run every run again)", path, (unsigned long long)at, why);
            break;
        }
        long long i = run_of(st->cfg, ids, rec.run.row.run_id);
        if (i >= 0) {
            st->count += !st->at[i];
            st->at[i] = at;
        }
        swp_record_free(&rec);
        at = next;
    }
    free(ids);
    if (rc) return rc;
    if (at < size) {
        st->dropped = size - at;
        if (ftruncate(st->log_fd, (off_t)at))
            return swp_error_set(err, SWP_EIO, "%s: cannot cut its torn last record (%s)", path,
                                 strerror(errno));
    }
    st->end = at;
    return SWP_OK;
}

/* Run i's checkpoint, when it has one and no record, read now: one that
 * cannot be read is refused before any run, not by the run that would
 * record it failed and remove it. */
static int check_checkpoint(const swp_store *st, size_t i, swp_error *err)
{
    char path[PATH_LEN];
    if (st->at[i]) return SWP_OK;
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
    struct by_id *ids = index_ids(cfg);
    int rc = ids ? SWP_OK : swp_error_set(err, SWP_ENOMEM, "out of memory");
    for (size_t k = 0; !rc && k < nrows; k++) {
        long long i = run_of(cfg, ids, rows[k].run_id);
        if (i < 0 || st->at[i]) continue;
        swp_record rec;
        memset(&rec, 0, sizeof rec);
        if (cat_read_run(cat, rows[k].run_id, &rec.run, &cerr)) {
            rc = swp_error_set(err, cerr.code, "%s: %s", cfg->output, cerr.msg);
            break;
        }
        rc = swp_store_put(st, (size_t)i, &rec, err);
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
    int rc = count_parts(st, &parts, err);
    if (!rc && parts) {
        free(stamped);
        return swp_error_set(err, SWP_EINVAL,
                             "%s: holds %zu parts of the layout before %s (one catalogue of "
                             "schema 1 per run), which this build does not read: finish the "
                             "sweep with the build that started it (%s), or remove the folder "
                             "to run it again", st->dir, parts, LOG,
                             st->started_by[0] ? st->started_by : "unknown");
    }
    int other = stamped ? strcmp(stamped, st->cfg->text) != 0 : 0;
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
    if (!st || !(st->at = calloc(cfg->n + 1, sizeof *st->at))) {
        free(st);
        return swp_error_set(err, SWP_ENOMEM, "out of memory");
    }
    st->cfg = cfg;
    st->lock_fd = st->log_fd = -1;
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
    if (!rc) rc = open_log(st, err);
    for (size_t i = 0; !rc && i < cfg->n; i++) rc = check_checkpoint(st, i, err);
    if (!rc && st->log_fd < 0) rc = make_log(st, err);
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
    if (st->log_fd >= 0) {
        fdatasync(st->log_fd);
        close(st->log_fd);
    }
    if (st->lock_fd >= 0) close(st->lock_fd);
    free(st->at);
    free(st);
}

/* ----------------------------------------------------------- catalogue */

/* Copies run i's record into `cat`, counts it, and reports a failure's
 * reason. */
static int copy_record(const swp_store *st, size_t i, cat_catalogue *cat, swp_summary *sum,
                       void (*note)(size_t, const char *, const char *, void *), void *ctx,
                       swp_error *err)
{
    swp_record rec;
    int rc = read_record(st, i, &rec, err);
    if (rc) return rc;
    cat_error cerr = {0};
    rc = cat_append(cat, &rec.run, &cerr);
    if (!rc) {
        /* cat_append took the row, so its status is one of the catalogue's */
        int s = cat_status_from_name(rec.run.row.status);
        int c = cat_class_from_name(rec.run.row.class_name);
        sum->status[s]++;
        sum->cls[c < 0 ? CAT_NCLASSES : c]++;
        sum->finished++;
        if (note && (s == CAT_STATUS_DIVERGED || s == CAT_STATUS_FAILED))
            note(i, rec.run.row.status, rec.reason, ctx);
    }
    swp_record_free(&rec);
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
    /* the records on disk before a catalogue says they are done */
    if (fdatasync(st->log_fd))
        return swp_error_set(err, SWP_EIO, "%s/" LOG ": cannot sync (%s)", st->dir,
                             strerror(errno));
    char tmp[PATH_LEN];
    snprintf(tmp, sizeof tmp, "%s.tmp", cfg->output);
    cat_catalogue *cat = NULL;
    cat_error cerr = {0};
    unsigned flags = CAT_OVERWRITE | (cfg->summary_only ? CAT_SUMMARY_ONLY : 0) |
                     (cfg->final_only ? CAT_FINAL_ONLY : 0);
    if (cat_create(tmp, fil_version(), cfg->raw, flags, &cat, &cerr))
        return swp_error_set(err, cerr.code == CAT_EINVAL ? SWP_EINVAL : SWP_EIO, "%s: %s",
                             cfg->output, cerr.msg);
    int rc = SWP_OK;
    for (size_t i = 0; !rc && i < cfg->n; i++)
        if (st->at[i]) rc = copy_record(st, i, cat, sum, note, ctx, err);
    if (cat_close(cat, &cerr) && !rc) rc = swp_error_set(err, SWP_EIO, "%s", cerr.msg);
    if (!rc && rename(tmp, cfg->output))
        rc = swp_error_set(err, SWP_EIO, "%s: cannot rename to %s (%s)", tmp, cfg->output,
                           strerror(errno));
    if (rc) remove(tmp);
    return rc;
}
