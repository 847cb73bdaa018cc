/* The MPI work farm: the only file of the project that talks MPI.
 *
 * Rank 0 is the master and a worker at once. It keeps the queue of unfinished
 * runs, largest expected cost first (the long runs start early, so the sweep
 * does not end on one long run), hands out run indices, and writes the records
 * the other ranks send back. Between its own runs, and during them from
 * fil_run's progress callback (1000 times a run), it polls for messages.
 * While more runs are queued than there are ranks, each worker holds one run
 * ahead: it starts the next the moment it sends a record, whatever the delay
 * until rank 0 polls again (a run with many short near-contact steps can poll
 * rarely). So N ranks keep N cores busy.
 *
 * Messages: worker -> 0: REQUEST (empty, once) and RESULT (the run index, then
 * the record's byte image); 0 -> worker: WORK (a run index, or -1: no more,
 * and whether a RESUME follows: the bytes of the run's checkpoint). Rank 0
 * answers a REQUEST with one or two WORKs and a RESULT with one WORK, or
 * nothing while the worker still holds a run.
 *
 * Stopping (SIGTERM on any rank, a cluster's preemption): every rank's run
 * ends after its step with a checkpoint. A worker sends it as CHECKPOINT
 * (the index, then the interrupted run file's bytes), then STOPPED, and
 * waits for its -1; rank 0 stores the checkpoints beside the parts, hands
 * out nothing more, and tells every worker that has not stopped STOP, which
 * the worker hears during its run, so that one signalled rank stops all. */
#include "sweep.h"

#include <limits.h>
#include <math.h>
#include <mpi.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum {
    TAG_REQUEST = 1,
    TAG_RESULT = 2,
    TAG_WORK = 3,
    TAG_CHECKPOINT = 4,
    TAG_RESUME = 5,
    TAG_STOP = 6,
    TAG_STOPPED = 7
};

/* The time left is worked out at most this often: it sums over the queue,
 * O(runs) at each record, which a sweep of 1e5 short runs cannot afford. */
#define ETA_EVERY_S 0.5

/* While it waits for a message, rank 0 looks at its stop flag this often. */
#define WAIT_POLL_S 0.002

/* A catalogue rebuild may take this share of the time at most, whatever the
 * checkpoint interval asks: with many parts a rebuild takes seconds. */
#define BUILD_SHARE 20.0

int swp_mpi_init(int *argc, char ***argv, int *rank, int *size, swp_error *err)
{
    if (MPI_Init(argc, argv) != MPI_SUCCESS)
        return swp_error_set(err, SWP_EFAIL, "MPI_Init failed");
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, rank);
    MPI_Comm_size(MPI_COMM_WORLD, size);
    /* Any number of ranks gives the same records, also on nodes of mixed
     * kinds: the kernel's AVX-512 build differs from the base build in the
     * last bits (solver/kernel_pick.c), so it runs only if every rank has
     * it, and otherwise every rank runs the base build. */
    int wide = fil_kernel_wide(), all = 0;
    if (MPI_Allreduce(&wide, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD) != MPI_SUCCESS)
        return swp_error_set(err, SWP_EFAIL, "MPI_Allreduce of the kernel's build failed");
    if (!all && setenv("FIL_KERNEL", "portable", 1))
        return swp_error_set(err, SWP_EFAIL, "setenv FIL_KERNEL failed");
    return SWP_OK;
}

void swp_mpi_finalize(void) { MPI_Finalize(); }

int swp_mpi_share(int *code, char **text, swp_error *err)
{
    int rank;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    long long head[2] = {*code, rank == 0 && *text ? (long long)strlen(*text) : 0};
    if (MPI_Bcast(head, 2, MPI_LONG_LONG, 0, MPI_COMM_WORLD) != MPI_SUCCESS)
        return swp_error_set(err, SWP_EFAIL, "MPI_Bcast of the config failed");
    *code = (int)head[0];
    if (head[1] > INT_MAX - 1)
        return swp_error_set(err, SWP_EINVAL, "config: %lld bytes, too long", head[1]);
    if (rank != 0) {
        *text = malloc((size_t)head[1] + 1);
        if (!*text) return swp_error_set(err, SWP_ENOMEM, "out of memory for the config");
        (*text)[head[1]] = '\0';
    }
    if (head[1] > 0 &&
        MPI_Bcast(*text, (int)head[1], MPI_CHAR, 0, MPI_COMM_WORLD) != MPI_SUCCESS)
        return swp_error_set(err, SWP_EFAIL, "MPI_Bcast of the config failed");
    return SWP_OK;
}

/* --------------------------------------------------------------- master */

#define AHEAD 2 /* runs a worker holds: the one it runs and the next (receive_result counts on two) */

struct rank_state {
    long long held[AHEAD]; /* handed out, no record yet; -1: free slot */
    long long current;     /* the held run under way (-1: none), since when */
    double since;
    int stopped;           /* told -1 */
};

struct master {
    const swp_config *cfg;
    swp_store *st;
    const swp_farm_opts *opts;
    size_t *order, norder, next;   /* the queue: order[next..norder) */
    struct rank_state *ranks;
    int size, active;              /* ranks > 0 not yet told to stop */
    int local;                     /* 1 while rank 0 runs one itself */
    size_t local_i;                /* which, since when */
    double local_since;
    int fatal;                     /* set: hand out nothing more */
    int stopping;                  /* set: a signal; hand out nothing more, collect checkpoints */
    size_t interrupted;            /* runs checkpointed */
    swp_error ferr;
    double t0;
    swp_eta eta;
    double eta_at, eta_s;          /* when the time left was last worked out, and it */
    double last_build, build_s;
    size_t fresh;                  /* parts since the last rebuild */
    double record_s;               /* time in finished() */
    swp_progress prog;
};

static void fail(struct master *m, const swp_error *e)
{
    if (!m->fatal) m->ferr = *e;
    m->fatal = 1;
}

static int holding(const struct rank_state *r)
{
    int n = 0;
    for (int k = 0; k < AHEAD; k++) n += r->held[k] >= 0;
    return n;
}

static void refresh_running(struct master *m)
{
    size_t busy = (size_t)m->local;
    for (int r = 1; r < m->size; r++) busy += holding(&m->ranks[r]) > 0;
    m->prog.running = busy;
}

/* The seconds left from `now`: the expected wall time (eta.c) of the queue
 * and of what each rank holds (the run under way given how long it has
 * run), shared by the ranks, and no less than the longest a rank has still
 * to run; -1 before the first run's record. */
static double time_left(const struct master *m, double now)
{
    if (m->eta.n == 0) return -1;
    double sum = 0, tail = 0;
    for (size_t k = m->next; k < m->norder; k++) sum += swp_eta_left_s(&m->eta, m->order[k], 0);
    for (int r = 0; r < m->size; r++) {
        const struct rank_state *rs = &m->ranks[r];
        double left = r == 0 && m->local ? swp_eta_left_s(&m->eta, m->local_i, now - m->local_since) : 0;
        for (int k = 0; r > 0 && k < AHEAD; k++)
            if (rs->held[k] >= 0)
                left += swp_eta_left_s(&m->eta, (size_t)rs->held[k],
                                       rs->held[k] == rs->current ? now - rs->since : 0);
        sum += left;
        tail = fmax(tail, left);
    }
    return fmax(sum / m->size, tail);
}

/* Run i's record is in: store it, count it, tell the caller. */
static void finished(struct master *m, size_t i, int rank, const swp_record *rec)
{
    const double start = MPI_Wtime();
    swp_error e = {0};
    if (!m->fatal && swp_store_put(m->st, i, rec, &e)) fail(m, &e);
    m->fresh++;
    swp_eta_add(&m->eta, i, rec->run.row.wall_s);
    swp_progress *p = &m->prog;
    p->finished++;
    int status = cat_status_from_name(rec->run.row.status);
    p->failed += status == CAT_STATUS_FAILED;
    p->diverged += status == CAT_STATUS_DIVERGED;
    double now = MPI_Wtime();
    p->elapsed_s = now - m->t0;
    if (m->eta_s < 0 || now - m->eta_at >= ETA_EVERY_S) {
        m->eta_s = time_left(m, now);
        m->eta_at = now;
    }
    p->eta_s = m->eta_s < 0 ? -1 : fmax(0, m->eta_s - (now - m->eta_at));
    p->index = i;
    p->rank = rank;
    p->rec = rec;
    refresh_running(m);
    if (m->opts->report) m->opts->report(p, m->opts->ctx);
    m->record_s += MPI_Wtime() - start;
}

static void send_fail(struct master *m, int rank)
{
    swp_error e;
    swp_error_set(&e, SWP_EFAIL, "MPI_Send to rank %d failed", rank);
    fail(m, &e);
}

/* Run i (or -1) to `rank`, with its checkpoint when the store has one. */
static void send_work(struct master *m, int rank, long long i)
{
    void *image = NULL;
    size_t len = 0;
    swp_error e = {0};
    if (i >= 0 && swp_store_get_checkpoint(m->st, (size_t)i, &image, &len, &e)) fail(m, &e);
    if (len > INT_MAX) {
        swp_error_set(&e, SWP_EFAIL, "run %lld: its checkpoint is over 2 GB", i);
        fail(m, &e);
        free(image);
        image = NULL;
    }
    long long msg[2] = {i, image != NULL};
    if (MPI_Send(msg, 2, MPI_LONG_LONG, rank, TAG_WORK, MPI_COMM_WORLD) != MPI_SUCCESS ||
        (image && MPI_Send(image, (int)len, MPI_BYTE, rank, TAG_RESUME, MPI_COMM_WORLD) !=
                      MPI_SUCCESS))
        send_fail(m, rank);
    if (image) m->prog.continued++;
    free(image);
}

/* From now on nothing is handed out, and every worker still going is told. */
static void begin_stop(struct master *m)
{
    if (m->stopping) return;
    m->stopping = 1;
    for (int r = 1; r < m->size; r++)
        if (!m->ranks[r].stopped &&
            MPI_Send(NULL, 0, MPI_BYTE, r, TAG_STOP, MPI_COMM_WORLD) != MPI_SUCCESS)
            send_fail(m, r);
}

/* Tops `rank` up: to one run, or to AHEAD while the queue holds more runs
 * than there are ranks (near the end a held run would wait while another
 * rank idles). A rank with nothing left to run and nothing held is stopped. */
static void hand_out(struct master *m, int rank)
{
    struct rank_state *r = &m->ranks[rank];
    if (r->stopped) return;
    int idle = holding(r) == 0;
    for (int k = 0; k < AHEAD && !m->fatal && !m->stopping && m->next < m->norder; k++) {
        int n = holding(r);
        if (n >= AHEAD || (n >= 1 && m->norder - m->next <= (size_t)m->size)) break;
        if (r->held[k] >= 0) continue;
        r->held[k] = (long long)m->order[m->next++];
        send_work(m, rank, r->held[k]);
        if (idle) {
            r->current = r->held[k];
            r->since = MPI_Wtime();
            idle = 0;
        }
    }
    if (holding(r) == 0) {
        r->stopped = 1;
        m->active--;
        send_work(m, rank, -1);
    }
}

/* The index a message of `len` bytes in buf begins with, when `rank` holds
 * that run: its slot, else -1 (a failure). */
static int held_slot(struct master *m, int rank, const char *buf, int len, long long *i)
{
    *i = -1;
    if ((size_t)len >= sizeof *i) memcpy(i, buf, sizeof *i);
    for (int k = 0; k < AHEAD; k++)
        if (*i >= 0 && m->ranks[rank].held[k] == *i) return k;
    swp_error e;
    swp_error_set(&e, SWP_EFAIL, "rank %d sent run %lld, which it does not hold", rank, *i);
    fail(m, &e);
    return -1;
}

/* A worker's checkpoint of run i: stored for the next start. */
static void receive_checkpoint(struct master *m, const MPI_Status *s)
{
    int len = 0, rank = s->MPI_SOURCE;
    MPI_Get_count(s, MPI_BYTE, &len);
    char *buf = malloc((size_t)len + 1);
    if (!buf) MPI_Abort(MPI_COMM_WORLD, SWP_ENOMEM);
    MPI_Recv(buf, len, MPI_BYTE, rank, TAG_CHECKPOINT, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    long long i;
    int slot = held_slot(m, rank, buf, len, &i);
    swp_error e = {0};
    if (slot >= 0) {
        m->ranks[rank].held[slot] = -1;
        if (swp_store_put_checkpoint(m->st, (size_t)i, buf + sizeof i, (size_t)len - sizeof i, &e))
            fail(m, &e);
        m->interrupted++;
    }
    free(buf);
    begin_stop(m);
}

static void receive_result(struct master *m, const MPI_Status *s)
{
    int len = 0, rank = s->MPI_SOURCE;
    MPI_Get_count(s, MPI_BYTE, &len);
    char *buf = malloc((size_t)len + 1);
    swp_error e = {0};
    if (!buf) {
        swp_error_set(&e, SWP_ENOMEM, "out of memory for the record of rank %d", rank);
        fail(m, &e);
        MPI_Recv(NULL, 0, MPI_BYTE, rank, TAG_RESULT, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        return;
    }
    MPI_Recv(buf, len, MPI_BYTE, rank, TAG_RESULT, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    long long i;
    struct rank_state *r = &m->ranks[rank];
    int slot = held_slot(m, rank, buf, len, &i);
    swp_record rec;
    if (slot >= 0 && swp_record_unpack(buf + sizeof i, (size_t)len - sizeof i, &rec, &e)) {
        fail(m, &e);
    } else if (slot >= 0) {
        r->held[slot] = -1;
        /* it began the run it still holds when it sent this record: at the
         * latest now, which rank 0 polls (the estimate errs long) */
        r->current = r->held[1 - slot];
        r->since = MPI_Wtime();
        finished(m, (size_t)i, rank, &rec);
        swp_record_free(&rec);
    }
    free(buf);
}

static void checkpoint(struct master *m)
{
    double now = MPI_Wtime(), every = m->opts->checkpoint_s;
    if (every <= 0 || m->fresh == 0 || m->fatal) return;
    if (every < BUILD_SHARE * m->build_s) every = BUILD_SHARE * m->build_s;
    if (now - m->last_build < every) return;
    swp_error e = {0};
    if (swp_store_build(m->st, NULL, NULL, NULL, &e)) fail(m, &e);
    m->last_build = MPI_Wtime();
    m->build_s = m->last_build - now;
    m->fresh = 0;
}

static void sleep_s(double s)
{
    struct timespec ts = {0, (long)(s * 1e9)};
    nanosleep(&ts, NULL);
}

/* Answers every message waiting (after waiting for one when `block`). The
 * wait is a poll, not MPI_Probe, so that a signal to rank 0 while it waits
 * stops the workers. */
static void service(struct master *m, int block)
{
    for (;;) {
        MPI_Status s;
        int flag = 0;
        if (m->opts->stop && *m->opts->stop) begin_stop(m);
        int rc = MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &s);
        if (rc == MPI_SUCCESS && block && !flag) {
            sleep_s(WAIT_POLL_S);
            continue;
        }
        if (rc != MPI_SUCCESS) {
            /* no word from the workers can come any more: give up on them
             * (mpirun ends them when rank 0 exits with an error) */
            swp_error e;
            swp_error_set(&e, SWP_EFAIL, "MPI_Probe failed: the workers are out of reach");
            fail(m, &e);
            m->active = 0;
            break;
        }
        block = 0;
        if (!flag) break;
        if (s.MPI_TAG == TAG_RESULT) receive_result(m, &s);
        else if (s.MPI_TAG == TAG_CHECKPOINT) receive_checkpoint(m, &s);
        else MPI_Recv(NULL, 0, MPI_BYTE, s.MPI_SOURCE, s.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        if (s.MPI_TAG == TAG_STOPPED) {
            /* it runs nothing more: what it held stays unfinished */
            for (int k = 0; k < AHEAD; k++) m->ranks[s.MPI_SOURCE].held[k] = -1;
            begin_stop(m);
        }
        hand_out(m, s.MPI_SOURCE);
    }
    checkpoint(m);
}

static void poll_messages(const fil_progress *p, void *ctx)
{
    (void)p;
    service(ctx, 0);
}

static void run_local(struct master *m)
{
    size_t i = m->order[m->next++];
    m->local = 1;
    m->local_i = i;
    m->local_since = MPI_Wtime();
    swp_record rec;
    swp_error e = {0};
    swp_run_opts ro = {m->size > 1 ? poll_messages : NULL, m, m->opts->stop, NULL, 0};
    void *resume = NULL, *image = NULL;
    size_t len = 0;
    if (swp_store_get_checkpoint(m->st, i, &resume, &ro.resume_len, &e)) fail(m, &e);
    ro.resume = resume;
    m->prog.continued += resume != NULL;
    /* a run without a record (out of memory) still gets one: the master must
     * hear back about every run it handed out */
    if (swp_record_make(&m->cfg->runs[i], &ro, &rec, &image, &len, &e))
        swp_record_failed(&m->cfg->runs[i], e.msg, &rec);
    free(resume);
    m->local = 0;
    if (image) {
        if (swp_store_put_checkpoint(m->st, i, image, len, &e)) fail(m, &e);
        m->interrupted++;
        begin_stop(m);
    } else {
        finished(m, i, 0, &rec);
    }
    free(image);
    swp_record_free(&rec);
}

/* Unfinished runs, largest expected cost first, ties in config order. */
struct queued {
    double cost;
    size_t i;
};

static int by_cost(const void *a, const void *b)
{
    const struct queued *x = a, *y = b;
    if (x->cost != y->cost) return x->cost < y->cost ? 1 : -1;
    return (x->i > y->i) - (x->i < y->i);
}

static int make_queue(struct master *m, swp_error *err)
{
    const swp_config *cfg = m->cfg;
    struct queued *q = malloc((cfg->n + 1) * sizeof *q);
    m->order = malloc((cfg->n + 1) * sizeof *m->order);
    if (!q || !m->order) {
        free(q);
        return swp_error_set(err, SWP_ENOMEM, "out of memory");
    }
    for (size_t i = 0; i < cfg->n; i++) {
        if (swp_store_has(m->st, i)) continue;
        q[m->norder++] = (struct queued){cfg->runs[i].cost, i};
    }
    qsort(q, m->norder, sizeof *q, by_cost);
    for (size_t k = 0; k < m->norder; k++) m->order[k] = q[k].i;
    free(q);
    return SWP_OK;
}

static int master(const swp_config *cfg, swp_store *st, const swp_farm_opts *opts, int size,
                  swp_error *err)
{
    struct master m;
    memset(&m, 0, sizeof m);
    m.cfg = cfg;
    m.st = st;
    m.opts = opts;
    m.size = size;
    m.active = size - 1;
    m.t0 = m.last_build = MPI_Wtime();
    m.eta_s = -1;
    m.prog.total = cfg->n;
    m.prog.finished = m.prog.resumed = swp_store_count(st);
    m.ranks = malloc((size_t)size * sizeof *m.ranks);
    /* without it no worker can be told to stop: nothing orderly is left */
    if (!m.ranks) MPI_Abort(MPI_COMM_WORLD, SWP_ENOMEM);
    for (int r = 0; r < size; r++) {
        m.ranks[r].stopped = 0;
        m.ranks[r].current = -1;
        for (int k = 0; k < AHEAD; k++) m.ranks[r].held[k] = -1;
    }
    int rc = make_queue(&m, err);
    if (!rc) rc = swp_eta_init(&m.eta, cfg, err);
    /* without a queue the workers still need their stop */
    if (rc) m.fatal = 1;
    for (;;) {
        service(&m, 0);
        if (!m.fatal && !m.stopping && m.next < m.norder) run_local(&m);
        else if (m.active > 0) service(&m, 1);
        else break;
    }
    if (opts->interrupted) *opts->interrupted = m.interrupted;
    if (opts->continued) *opts->continued = m.prog.continued;
    if (opts->record_s) *opts->record_s = m.record_s;
    free(m.order);
    free(m.ranks);
    swp_eta_free(&m.eta);
    if (!rc && m.fatal) {
        *err = m.ferr;
        rc = m.ferr.code ? m.ferr.code : SWP_EFAIL;
    }
    return rc;
}

/* --------------------------------------------------------------- worker */

struct held_run {
    long long i;
    void *resume; /* its checkpoint's bytes, or NULL */
    size_t len;
};

static void drop(struct held_run *held, int *nheld)
{
    for (int k = 0; k < *nheld; k++) free(held[k].resume);
    *nheld = 0;
}

/* Takes the WORKs (and their RESUMEs) that have arrived, waiting for one only
 * when it holds nothing and has not been told -1; returns how many it holds,
 * -1 on an MPI failure. */
static int collect(struct held_run *held, int *nheld, int *told)
{
    for (;;) {
        int flag = 0;
        if (*nheld == 0 && !*told) flag = 1;
        else if (*told || MPI_Iprobe(0, TAG_WORK, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE) != MPI_SUCCESS)
            flag = 0;
        if (!flag) return *nheld;
        long long msg[2];
        if (MPI_Recv(msg, 2, MPI_LONG_LONG, 0, TAG_WORK, MPI_COMM_WORLD, MPI_STATUS_IGNORE) !=
            MPI_SUCCESS)
            return -1;
        void *resume = NULL;
        int len = 0;
        if (msg[0] >= 0 && msg[1]) {
            MPI_Status s;
            if (MPI_Probe(0, TAG_RESUME, MPI_COMM_WORLD, &s) != MPI_SUCCESS) return -1;
            MPI_Get_count(&s, MPI_BYTE, &len);
            if (!(resume = malloc((size_t)len + 1))) MPI_Abort(MPI_COMM_WORLD, SWP_ENOMEM);
            if (MPI_Recv(resume, len, MPI_BYTE, 0, TAG_RESUME, MPI_COMM_WORLD, MPI_STATUS_IGNORE) !=
                MPI_SUCCESS)
                return -1;
        }
        if (msg[0] < 0) *told = 1;
        else if (*nheld < AHEAD) held[(*nheld)++] = (struct held_run){msg[0], resume, (size_t)len};
        else free(resume);
    }
}

/* STOP from rank 0 (another rank was signalled) sets this rank's flag. */
static void poll_stop(const fil_progress *p, void *ctx)
{
    (void)p;
    volatile sig_atomic_t *stop = ctx;
    int flag = 0;
    if (MPI_Iprobe(0, TAG_STOP, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE) == MPI_SUCCESS && flag) {
        MPI_Recv(NULL, 0, MPI_BYTE, 0, TAG_STOP, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        *stop = 1;
    }
}

/* Sends run i's record, or its checkpoint when it was stopped. */
static int send_back(const swp_config *cfg, long long i, const swp_run_opts *ro)
{
    swp_record rec;
    swp_error e = {0};
    char *buf = NULL;
    void *image = NULL;
    size_t len = 0;
    int tag = TAG_RESULT;
    int rc = swp_record_make(&cfg->runs[i], ro, &rec, &image, &len, &e);
    if (!rc && image) {
        tag = TAG_CHECKPOINT;
        buf = image;
    } else if (!rc) {
        rc = swp_record_pack(&rec, &buf, &len, &e);
        swp_record_free(&rec);
    }
    if (!rc && len > INT_MAX - 8)
        rc = swp_error_set(&e, SWP_ENOMEM, "run %s: record over 2 GB", cfg->runs[i].id);
    if (rc) {
        free(buf);
        tag = TAG_RESULT;
        swp_record_failed(&cfg->runs[i], e.msg, &rec);
        if (swp_record_pack(&rec, &buf, &len, &e)) MPI_Abort(MPI_COMM_WORLD, SWP_ENOMEM);
        swp_record_free(&rec);
    }
    /* the index first: rank 0 may hold two of ours */
    char *msg = malloc(len + sizeof i);
    if (!msg) MPI_Abort(MPI_COMM_WORLD, SWP_ENOMEM);
    memcpy(msg, &i, sizeof i);
    memcpy(msg + sizeof i, buf, len);
    free(buf);
    rc = MPI_Send(msg, (int)(len + sizeof i), MPI_BYTE, 0, tag, MPI_COMM_WORLD);
    free(msg);
    return rc == MPI_SUCCESS ? SWP_OK : SWP_EFAIL;
}

static int worker(const swp_config *cfg, volatile sig_atomic_t *stop)
{
    struct held_run held[AHEAD];
    int nheld = 0, told = 0, got;
    MPI_Send(NULL, 0, MPI_BYTE, 0, TAG_REQUEST, MPI_COMM_WORLD);
    while ((got = collect(held, &nheld, &told)) > 0) {
        poll_stop(NULL, (void *)stop);
        if (*stop) break;
        struct held_run run = held[0];
        memmove(held, held + 1, (size_t)--nheld * sizeof *held);
        swp_run_opts ro = {poll_stop, (void *)stop, stop, run.resume, run.len};
        int rc = send_back(cfg, run.i, &ro);
        free(run.resume);
        if (rc) {
            drop(held, &nheld);
            return rc;
        }
    }
    /* stopped with runs still to come: say so, and wait for the -1 */
    if (got > 0 && MPI_Send(NULL, 0, MPI_BYTE, 0, TAG_STOPPED, MPI_COMM_WORLD) != MPI_SUCCESS)
        got = -1;
    while (got >= 0 && !told) {
        drop(held, &nheld);
        got = collect(held, &nheld, &told);
    }
    drop(held, &nheld);
    poll_stop(NULL, (void *)stop); /* a STOP sent before the -1 */
    return got < 0 ? SWP_EFAIL : SWP_OK;
}

int swp_farm_run(const swp_config *cfg, swp_store *st, const swp_farm_opts *opts, swp_error *err)
{
    int rank, size;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    if (rank == 0) return master(cfg, st, opts, size, err);
    volatile sig_atomic_t unused = 0;
    int rc = worker(cfg, opts->stop ? opts->stop : &unused);
    return rc ? swp_error_set(err, rc, "rank %d: MPI communication with rank 0 failed", rank) : rc;
}
