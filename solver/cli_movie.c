/* filament movie RUN.h5 -o MOVIE.mp4|.gif [--fps N] [--title T] [--force] [--json]:
 * one frame per snapshot of a run file, drawn by gnuplot into PNG files in a
 * temporary folder and encoded by ffmpeg (both Debian packages,
 * tools/install-deps). */
#define _GNU_SOURCE
#include "cli.h"
#include "fil_positions.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/wait.h>
#include <unistd.h>

static const char usage[] =
    "usage: filament movie RUN.h5 -o MOVIE.mp4|MOVIE.gif [--fps N] [--title TEXT]\n"
    "                      [--force] [--json]\n"
    "\n"
    "Draws every snapshot of a run file (/particles/filament/position,\n"
    "docs/runfile.md) as one frame: the filament as a line, on equal axes fixed\n"
    "over the whole movie, the stations in contact marked in red (two stations\n"
    "more than 4 epsilon apart in arc length and closer than 3 epsilon in the\n"
    "plane, epsilon the run's contact radius, /parameters epsilon), and in the\n"
    "title the time and the energy (/observables/energy, interpolated at the\n"
    "snapshot's time). gnuplot draws the frames in a temporary folder (TMPDIR,\n"
    "default /tmp), removed afterwards; ffmpeg encodes them, H.264 for .mp4 and\n"
    "a palette GIF for .gif, chosen by the extension.\n"
    "\n"
    "  -o, --output FILE  the movie (required), .mp4 or .gif; written under a\n"
    "                     temporary name and renamed when complete. Its folder\n"
    "                     must exist and be writable, and FILE must not exist\n"
    "  --force            overwrite FILE if it exists\n"
    "  --fps N            frames per second, an integer in [1, 120] (default 10):\n"
    "                     the movie lasts snapshots / N seconds\n"
    "  --title TEXT       the start of every frame's title (default: the run\n"
    "                     file's name)\n"
    "  --json             print a summary object on stdout: output, frames, fps,\n"
    "                     duration_s, epsilon, contact_frames (frames with a\n"
    "                     contact)\n"
    "  -h, --help         this text\n"
    "\n"
    "Exit 2 on bad input (options, a file that is not a run file, a missing or\n"
    "malformed field, named), 1 when gnuplot or ffmpeg is missing or fails.\n";

#define WIDTH 960
#define HEIGHT 540
/* the plot area as fractions of the canvas, fixed so that the ranges can be
 * chosen to give both axes the same scale */
#define LEFT 0.10
#define RIGHT 0.98
#define BOTTOM 0.17
#define TOP 0.90

/* Marks in `mark` the stations of snapshot k in contact: more than 4 epsilon
 * apart in arc length (s = i/(m-1)) and closer than 3 epsilon in the plane,
 * the rule of the solver's grid refinement (docs/scene.md). Returns how many. */
static size_t contacts(const fil_frames *r, size_t k, unsigned char *mark)
{
    const double *p = r->xy + 2 * r->m * k, d2 = 9 * r->epsilon * r->epsilon;
    const double M = (double)(r->m - 1);
    size_t gap = (size_t)floor(4 * r->epsilon * M) + 1, count = 0;
    memset(mark, 0, r->m);
    for (size_t i = 0; i + gap < r->m; i++)
        for (size_t j = i + gap; j < r->m; j++) {
            double dx = p[2 * j] - p[2 * i], dy = p[2 * j + 1] - p[2 * i + 1];
            if (dx * dx + dy * dy < d2) {
                count += !mark[i] + !mark[j];
                mark[i] = mark[j] = 1;
            }
        }
    return count;
}

/* A gnuplot single-quoted string: '' is its only escape. */
static void gp_string(FILE *f, const char *s)
{
    fputc('\'', f);
    for (; *s; s++) {
        if (*s == '\'') fputc('\'', f);
        fputc(*s, f);
    }
    fputc('\'', f);
}

/* The ranges: the bounding box of every snapshot with a margin, widened
 * along one axis so that both have the same scale on the plot area. */
static void ranges(const fil_frames *r, double *x0, double *x1, double *y0, double *y1)
{
    double xlo = INFINITY, xhi = -INFINITY, ylo = INFINITY, yhi = -INFINITY;
    for (size_t i = 0; i < r->n * r->m; i++) {
        xlo = fmin(xlo, r->xy[2 * i]);
        xhi = fmax(xhi, r->xy[2 * i]);
        ylo = fmin(ylo, r->xy[2 * i + 1]);
        yhi = fmax(yhi, r->xy[2 * i + 1]);
    }
    double pad = fmax(0.05 * fmax(xhi - xlo, yhi - ylo), 3 * r->epsilon);
    double w = xhi - xlo + 2 * pad, h = yhi - ylo + 2 * pad;
    const double aspect = (RIGHT - LEFT) * WIDTH / ((TOP - BOTTOM) * HEIGHT);
    if (w / h < aspect) w = h * aspect;
    else h = w / aspect;
    *x0 = 0.5 * (xlo + xhi - w);
    *x1 = *x0 + w;
    *y0 = 0.5 * (ylo + yhi - h);
    *y1 = *y0 + h;
}

/* The gnuplot script that draws frame00000.png ... in the folder it runs in. */
static int write_script(const char *script, const fil_frames *r, const char *title,
                        const char *terminal, size_t *contact_frames)
{
    FILE *f = fopen(script, "w");
    unsigned char *mark = malloc(r->m);
    if (!f || !mark) {
        if (f) fclose(f);
        free(mark);
        return cli_fail("movie", 1, "%s: cannot write (%s)", script, strerror(errno));
    }
    double x0, x1, y0, y1;
    ranges(r, &x0, &x1, &y0, &y1);
    fprintf(f, "set terminal %s size %d,%d font ',13'\n", terminal, WIDTH, HEIGHT);
    fprintf(f, "set lmargin at screen %g; set rmargin at screen %g\n", LEFT, RIGHT);
    fprintf(f, "set bmargin at screen %g; set tmargin at screen %g\n", BOTTOM, TOP);
    fprintf(f, "set xrange [%.9g:%.9g]; set yrange [%.9g:%.9g]\n", x0, x1, y0, y1);
    fprintf(f, "set xlabel 'x / L'; set ylabel 'y / L'\n");
    fprintf(f, "set label 1 'red: stations in contact (|s - s''| > 4ε, |x - x''| < 3ε, "
               "ε = %g)' at screen %g, screen 0.025 font ',11' noenhanced\n", r->epsilon, LEFT);
    *contact_frames = 0;
    for (size_t k = 0; k < r->n; k++) {
        const double *p = r->xy + 2 * r->m * k;
        size_t nc = contacts(r, k, mark);
        *contact_frames += nc > 0;
        char text[FIL_PATH_MAX + 128];
        snprintf(text, sizeof text, "%s    t = %.4e    E = %.6g    (%zu/%zu)", title, r->t[k],
                 r->energy[k], k + 1, r->n);
        fprintf(f, "set output 'frame%05zu.png'\nset title ", k);
        gp_string(f, text);
        fputs(" noenhanced\n$s << EOD\n", f);
        for (size_t i = 0; i < r->m; i++) fprintf(f, "%.7g %.7g\n", p[2 * i], p[2 * i + 1]);
        fputs("EOD\n", f);
        if (nc) {
            fputs("$c << EOD\n", f);
            for (size_t i = 0; i < r->m; i++)
                if (mark[i]) fprintf(f, "%.7g %.7g\n", p[2 * i], p[2 * i + 1]);
            fputs("EOD\n", f);
        }
        fprintf(f, "plot $s with lines lw 2 lc rgb '#1f4e9c' notitle%s\n",
                nc ? ", $c with points pt 7 ps 0.7 lc rgb '#d62728' notitle" : "");
    }
    free(mark);
    if (fclose(f)) return cli_fail("movie", 1, "%s: cannot write (%s)", script, strerror(errno));
    return 0;
}

/* A signal while gnuplot or ffmpeg runs: stop the child, remove the
 * temporary files, then die of the signal. */
static volatile sig_atomic_t stop_signal;
static void on_signal(int sig) { stop_signal = sig; }

/* Runs argv (argv[0] searched in PATH) in folder `dir` (NULL: here), its
 * output into `log`; returns its exit status, 127 when it could not start,
 * -1 when stopped by a signal. */
static int spawn(const char *dir, char *const argv[], const char *log)
{
    if (stop_signal) return -1;
    pid_t pid = fork();
    if (pid < 0) return 127;
    if (pid == 0) {
        int fd = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644), in = open("/dev/null", O_RDONLY);
        if (fd < 0 || in < 0 || dup2(fd, 1) < 0 || dup2(fd, 2) < 0 || dup2(in, 0) < 0 ||
            (dir && chdir(dir)))
            _exit(127);
        execvp(argv[0], argv);
        _exit(127);
    }
    int status;
    while (waitpid(pid, &status, 0) < 0)
        if (errno == EINTR && stop_signal) kill(pid, SIGTERM);
    if (stop_signal || !WIFEXITED(status)) return -1;
    return WEXITSTATUS(status);
}

/* The last line of a log, for the message of a failed tool. */
static void last_line(const char *log, char *buf, size_t n)
{
    buf[0] = '\0';
    FILE *f = fopen(log, "r");
    char line[512];
    while (f && fgets(line, sizeof line, f))
        if (line[0] != '\n') snprintf(buf, n, "%s", line);
    if (f) fclose(f);
    buf[strcspn(buf, "\n")] = '\0';
}

static int in_path(const char *name)
{
    const char *path = getenv("PATH");
    char buf[FIL_PATH_MAX];
    while (path && *path) {
        size_t len = strcspn(path, ":");
        snprintf(buf, sizeof buf, "%.*s/%s", (int)len, path, name);
        if (access(buf, X_OK) == 0) return 1;
        path += len + (path[len] == ':');
    }
    return 0;
}

static void remove_folder(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    char path[FIL_PATH_MAX + 256];
    while (d && (e = readdir(d)))
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) {
            snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
            remove(path);
        }
    if (d) closedir(d);
    if (rmdir(dir)) fprintf(stderr, "filament movie: warning: %s: not removed\n", dir);
}

struct movie {
    const char *out, *title;
    int fps, gif;
    char tmp[FIL_PATH_MAX + 32]; /* the movie before its rename */
    char dir[FIL_PATH_MAX];      /* the frames */
};

/* Frames, then the movie at m->tmp; returns the exit code. */
static int render(struct movie *m, const fil_frames *r, size_t *contact_frames)
{
    char script[FIL_PATH_MAX + 32], log[FIL_PATH_MAX + 32], why[512];
    snprintf(script, sizeof script, "%s/frames.gp", m->dir);
    snprintf(log, sizeof log, "%s/log", m->dir);
    char *probe[] = {"gnuplot", "-e", "set terminal pngcairo", NULL};
    const char *terminal = spawn(NULL, probe, log) == 0 ? "pngcairo" : "png";
    int rc = write_script(script, r, m->title, terminal, contact_frames);
    if (rc) return rc;
    char *draw[] = {"gnuplot", script, NULL};
    if ((rc = spawn(m->dir, draw, log))) {
        last_line(log, why, sizeof why);
        return rc < 0 ? 1 : cli_fail("movie", 1, "gnuplot failed (exit %d): %s", rc, why);
    }
    /* the frames' pattern is ffmpeg's printf-like one: a % of the folder doubled */
    char pattern[2 * FIL_PATH_MAX + 32], fps[16];
    size_t j = 0;
    for (const char *c = m->dir; *c && j < sizeof pattern - 20; c++) {
        if (*c == '%') pattern[j++] = '%';
        pattern[j++] = *c;
    }
    snprintf(pattern + j, sizeof pattern - j, "/frame%%05d.png");
    snprintf(fps, sizeof fps, "%d", m->fps);
    char *mp4[] = {"ffmpeg", "-nostdin", "-hide_banner", "-loglevel", "error", "-y",
                   "-framerate", fps, "-i", pattern, "-c:v", "libx264", "-pix_fmt", "yuv420p",
                   "-movflags", "+faststart", "-f", "mp4", m->tmp, NULL};
    char *gif[] = {"ffmpeg", "-nostdin", "-hide_banner", "-loglevel", "error", "-y",
                   "-framerate", fps, "-i", pattern, "-vf",
                   "split[a][b];[a]palettegen[p];[b][p]paletteuse", "-loop", "0", "-f", "gif",
                   m->tmp, NULL};
    if ((rc = spawn(NULL, m->gif ? gif : mp4, log))) {
        last_line(log, why, sizeof why);
        return rc < 0 ? 1 : cli_fail("movie", 1, "ffmpeg failed (exit %d): %s", rc, why);
    }
    return 0;
}

static int extension_is(const char *path, const char *ext)
{
    size_t n = strlen(path), e = strlen(ext);
    return n > e && !strcasecmp(path + n - e, ext);
}

/* The tools the movie needs, and its temporary folder. */
static int prepare(struct movie *m)
{
    const char *tools[] = {"gnuplot", "ffmpeg"};
    for (size_t i = 0; i < 2; i++)
        if (!in_path(tools[i]))
            return cli_fail("movie", 1, "%s: not found in PATH (a Debian package that "
                            "tools/install-deps installs: make deps, as root)", tools[i]);
    const char *tmpdir = getenv("TMPDIR");
    snprintf(m->dir, sizeof m->dir, "%s/filament-movie-XXXXXX", tmpdir && *tmpdir ? tmpdir : "/tmp");
    if (!mkdtemp(m->dir)) return cli_fail("movie", 1, "%s: cannot create (%s)", m->dir, strerror(errno));
    return 0;
}

int cli_movie(int argc, char **argv)
{
    static const struct option opts[] = {{"output", required_argument, 0, 'o'},
                                         {"fps", required_argument, 0, 'r'},
                                         {"title", required_argument, 0, 't'},
                                         {"force", no_argument, 0, 'f'},
                                         {"json", no_argument, 0, 'j'},
                                         {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    struct movie m = {.fps = 10};
    int force = 0, json = 0, c;
    double fps;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, ":o:h", opts, NULL)) != -1) {
        switch (c) {
        case 'o': m.out = optarg; break;
        case 'r':
            if (cli_number("movie", "--fps", optarg, 1, 120, &fps)) return 2;
            if (fps != floor(fps)) return cli_fail("movie", 2, "--fps: %s is not an integer", optarg);
            m.fps = (int)fps;
            break;
        case 't': m.title = optarg; break;
        case 'f': force = 1; break;
        case 'j': json = 1; break;
        case 'h': fputs(usage, stdout); return 0;
        default: return cli_bad_option("movie", c, argv);
        }
    }
    if (optind != argc - 1) return cli_fail("movie", 2, "expected one RUN.h5 (try --help)");
    if (!m.out) return cli_fail("movie", 2, "-o/--output: missing (where to write the movie)");
    m.gif = extension_is(m.out, ".gif");
    if (!m.gif && !extension_is(m.out, ".mp4"))
        return cli_fail("movie", 2, "-o: %s: the extension must be .mp4 or .gif", m.out);
    if (cli_check_output("movie", m.out, force)) return 2;
    const char *path = argv[optind];
    if (!m.title) {
        const char *slash = strrchr(path, '/');
        m.title = slash ? slash + 1 : path;
    }
    if (access(path, R_OK)) return cli_fail("movie", 2, "%s: %s", path, strerror(errno));
    fil_frames r;
    fil_error err = {0};
    int rc = fil_read_frames(path, &r, &err);
    if (rc) return cli_fail("movie", base_exit_code(rc), "%s", err.msg);
    if ((rc = prepare(&m))) {
        fil_frames_free(&r);
        return rc;
    }
    snprintf(m.tmp, sizeof m.tmp, "%s.tmp.%ld", m.out, (long)getpid());
    struct sigaction sa = {.sa_handler = on_signal}, old_int, old_term;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    size_t contact_frames = 0;
    rc = render(&m, &r, &contact_frames);
    remove_folder(m.dir);
    if (!rc && !stop_signal && rename(m.tmp, m.out))
        rc = cli_fail("movie", 1, "%s: cannot rename the movie into place (%s)", m.out,
                      strerror(errno));
    if (rc || stop_signal) remove(m.tmp);
    sigaction(SIGINT, &old_int, NULL);
    sigaction(SIGTERM, &old_term, NULL);
    if (stop_signal) {
        fil_frames_free(&r);
        raise(stop_signal);
        return 1;
    }
    if (!rc && json)
        rc = cli_print_json(json_pack("{ss sI si sf sf sI}", "output", m.out, "frames",
                                      (json_int_t)r.n, "fps", m.fps, "duration_s",
                                      (double)r.n / m.fps, "epsilon", r.epsilon,
                                      "contact_frames", (json_int_t)contact_frames));
    fil_frames_free(&r);
    return rc;
}
