/* Scenes: strict JSON parsing (docs/scene.md). Every rejection names the JSON
 * path of the field and its value. */
#include "fil_internal.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define FIL_X(id, name) name,
static const char *const shape_names[FIL_NSHAPES] = {FIL_SHAPES(FIL_X)};
#undef FIL_X

const char *fil_shape_name(int shape)
{
    return shape >= 0 && shape < FIL_NSHAPES ? shape_names[shape] : NULL;
}

double fil_force_at(const fil_force_schedule *f, double t)
{
    double F = 0.0;
    for (int i = 0; i < f->n; i++)
        if (t >= f->t_start[i]) F = f->force[i];
    return F;
}

void fil_scene_defaults(fil_scene *sc)
{
    memset(sc, 0, sizeof *sc);
    sc->force.n = 1;
    sc->delta = 0.01;
    sc->epsilon = -1.0; /* = delta, resolved after parsing */
    sc->p = 12.0;
    sc->kernel_domain = FIL_KERNEL_TANGENT;
    sc->initial.noise_modes = 8;
    sc->initial.gap = 0.1;
    sc->initial.fold = 0.5;
    sc->contact = 1;
    sc->contact_width = FIL_BARRIER_WIDTH;
    sc->contact_drag = 0.0;
    sc->refine_bends = 0;
    sc->equilibrium_probe = FIL_REST_PROBE;
    sc->equilibrium_window = FIL_REST_WINDOW;
    fil_preset("standard", sc, NULL);
}

/* Presets: M, dt and the arc-length penalty beta: draft and standard use
 * beta dt = FIL_BETA_DT, paper the paper's 5e6 at 1e-8. Their accuracy:
 * docs/tradeoff.md. */
#define BETA_DT FIL_BETA_DT
/* The largest step a scene admits. With an error tolerance
 * (resolution.tol) dt is the largest step, by default DT_MAX, so that the
 * physical and contact limits (step.c) bound the step; beta = BETA_DT/dt
 * there as for {M, dt}. An explicit beta is refused: at the default dt it
 * would mean nothing. */
#define DT_MAX 1e-3
/* The implicit step's penalty, which has no stability bound there. The
 * discrete tension equation leaves a stretch source that grows with the
 * curvature (k h ~ 0.2 at the bends of a fold), and the stretch it leaves is
 * about that source over beta: on Fig. 5a's scene (M = 200, refined to 400,
 * tol 1e-6) beta = 1e6 stretched by 1.9e-2 before contact, 1e8 tore at a
 * lobe's tip at t = 1.8e-4 (8e-3 there, growing), 1e10 kept 1.3e-4. */
#define IMPLICIT_BETA 1e10
/* ... at least IMPLICIT_BETA_SCALE Omega/epsilon^2. The source grows with
 * the tension and the curvature of the folds, |T| k^2 ~ Omega/epsilon^2,
 * and the long filaments' (epsilon = 2e-3, Omega = 1e5: a hundred times
 * Omega/epsilon^2 of any scene at epsilon = 0.01) outgrew 1e10: the
 * hairpin of configs/long/hairpin-1e5.json crept to a stretch of 0.2 at
 * t = 5.7e-7 at a bend of k epsilon = 0.7 (the penalty's rate there
 * swamped by the row's 5% discretisation error of terms of 1e11,
 * docs/performance.md). Scaled so that every scene at epsilon = 0.01 up to
 * the model's limit, Omega = 2.5e4, keeps 1e10, bit for bit: at 1e12 the
 * hairpin held 0.5% to t = 8.2e-7, where a kink of k epsilon = 2 between
 * two strands tore it, and the sine of configs/long/sine-1e5.json ran to
 * 1.24e-6 against 9.05e-7; 1e13 held the hairpin at 0.7% to 6.9e-7 at the
 * same cost a step. A larger beta everywhere costs Newton: Fig. 5a at
 * standard to t = 2e-3 at 1e12 formed 1830 Jacobians against 419 and took
 * 13.5 CPU s against 5.9. */
#define IMPLICIT_BETA_SCALE 40.0
#define TOL_M 200
/* The finest grid a scene may ask for, also in contact (resolution.M,
 * refine): twice the largest grid measured (M = 8000, the kernel's tree,
 * docs/performance.md); the implicit step's Jacobian and the kernel's
 * tables grow with M beyond what any scene here has needed. */
#define M_MAX 20000
/* Stations per contact radius in contact. Fig. 5a's folded accordion is
 * converged from h = epsilon/4 on (M = 400 and 600 agree to 1e-4 in energy);
 * at epsilon/2 and epsilon/3 it keeps another state, 3% lower, that the
 * contact rule's work leaves at finer grids (docs/validation.md, section 4).
 */
#define REFINE 4.0
/* The IMEX step's contact step (scene.contact_step; the implicit step has
 * none): at 0.5 Fig. 5a's accordion is the one of 0.25 to 5e-4 in energy
 * with 1.8 times fewer steps, at 1 it folds into another (docs/scene.md);
 * the presets keep 0.25. */
#define CONTACT_STEP_SAFE 0.25
/* The standard preset is the implicit step at STANDARD_TOL: on Fig. 5a's
 * scene without a stop it is 23 times faster than paper to t = 2e-3 (10.3 s
 * against 239 CPU s, energy 0.18% above paper's) and its folded rest takes
 * 2e3 steps per 1e-3 (docs/tradeoff.md). At tol 1e-4 the same run took
 * longer (18 s: larger steps that Newton refused 134 times).
 * The draft preset, the quick look, is the implicit step at DRAFT_TOL on
 * M = 100, refined in contact as standard: Fig. 5a to t = 2e-3 in 4.8 CPU
 * s (standard 7.9 s), energy -2729.6 (paper's -2734.6), no pair closer
 * than 1.75 epsilon, and with the stop certified at t = 3.1e-3 in 6.1 s.
 * The IMEX draft it replaced (M = 100, dt = 5e-8, no refinement) took
 * 20.1 s for -2824.1, its free ends 1.21 epsilon from a strand in 19 of
 * 21 snapshots. Refined only to epsilon/2 it took 3.0 s for -2715.5, but
 * with the stop it never rested (t_end = 5e-3: the folded shape kept
 * changing by more than the rest tolerance). */
#define STANDARD_TOL 1e-5
#define DRAFT_TOL 1e-4
static const struct preset {
    const char *name;
    int M;
    double dt, tol, beta, refine, contact_step;
    int tension_implicit;
    enum fil_integrator integrator;
} presets[] = {
    {"draft", 100, DT_MAX, DRAFT_TOL, IMPLICIT_BETA, REFINE, CONTACT_STEP_SAFE, 1,
     FIL_INTEGRATOR_IMPLICIT},
    {"standard", 200, DT_MAX, STANDARD_TOL, IMPLICIT_BETA, REFINE, CONTACT_STEP_SAFE, 1,
     FIL_INTEGRATOR_IMPLICIT},
    {"paper", 600, 1e-8, 0.0, 5e6, REFINE, CONTACT_STEP_SAFE, 0, FIL_INTEGRATOR_IMEX},
};

/* Trace points per run at the least. */
#define TRACE_POINTS 1000

double fil_scene_trace_interval(const fil_scene *sc)
{
    return sc->output_every > 0 && sc->output_every / 10 < sc->t_end / TRACE_POINTS
               ? sc->output_every / 10
               : sc->t_end / TRACE_POINTS;
}

int fil_scene_contact_M(const fil_scene *sc)
{
    if (!sc->contact || sc->refine <= 0) return sc->M;
    double need = ceil(sc->refine / sc->epsilon * (1 - 1e-12));
    return need > sc->M ? (int)fmin(need, 1e9) : sc->M;
}

int fil_scene_finest_M(const fil_scene *sc)
{
    int contact = fil_scene_contact_M(sc);
    if (!sc->refine_bends || !sc->contact || contact >= M_MAX) return contact;
    return 2 * contact < M_MAX ? 2 * contact : M_MAX;
}

int fil_preset(const char *name, fil_scene *sc, fil_error *err)
{
    for (size_t i = 0; i < sizeof presets / sizeof presets[0]; i++) {
        if (strcmp(name, presets[i].name)) continue;
        snprintf(sc->preset, sizeof sc->preset, "%s", name);
        sc->M = presets[i].M;
        sc->dt = presets[i].dt;
        sc->tol = presets[i].tol;
        sc->beta = presets[i].beta;
        sc->refine = presets[i].refine;
        sc->contact_step = presets[i].contact_step;
        sc->tension_implicit = presets[i].tension_implicit;
        sc->integrator = presets[i].integrator;
        sc->contact_barrier = sc->integrator == FIL_INTEGRATOR_IMPLICIT; /* parse_contact */
        return FIL_OK;
    }
    return fil_error_set(err, FIL_EINVAL,
                         "resolution: unknown preset \"%s\" (draft, standard, paper)", name);
}

/* ---- field readers: path is the JSON path of the parent object ---- */

/* obj[key], or NULL when absent: then *rc says whether that is an error */
static json_t *lookup(const json_t *obj, const char *path, const char *key, int required,
                      int *rc, fil_error *err)
{
    json_t *v = json_object_get(obj, key);
    *rc = !v && required ? fil_error_set(err, FIL_EINVAL, "%s%s%s: missing (required)", path,
                                         *path ? "." : "", key)
                         : FIL_OK;
    return v;
}

static int get_number(const json_t *obj, const char *path, const char *key, int required,
                      double lo, double hi, int lo_open, double *out, fil_error *err)
{
    int rc;
    json_t *v = lookup(obj, path, key, required, &rc, err);
    if (!v) return rc;
    const char *dot = *path ? "." : "";
    char text[BASE_DESCRIBE_MAX];
    base_json_describe(v, text);
    if (!json_is_number(v))
        return fil_error_set(err, FIL_EINVAL, "%s%s%s: %s is not a number", path, dot, key, text);
    double x = json_number_value(v);
    if (!isfinite(x) || x < lo || x > hi || (lo_open && x == lo))
        return fil_error_set(err, FIL_EINVAL, "%s%s%s: %s is out of range %s%g, %g]", path, dot,
                             key, text, lo_open ? "(" : "[", lo, hi);
    *out = x;
    return FIL_OK;
}

static int get_int(const json_t *obj, const char *path, const char *key, int required,
                   long lo, long hi, long *out, fil_error *err)
{
    int rc;
    json_t *v = lookup(obj, path, key, required, &rc, err);
    if (!v) return rc;
    const char *dot = *path ? "." : "";
    char text[BASE_DESCRIBE_MAX];
    base_json_describe(v, text);
    if (!json_is_integer(v))
        return fil_error_set(err, FIL_EINVAL, "%s%s%s: %s is not an integer", path, dot, key,
                             text);
    long x = (long)json_integer_value(v);
    if (x < lo || x > hi)
        return fil_error_set(err, FIL_EINVAL, "%s%s%s: %s is out of range [%ld, %ld]", path, dot,
                             key, text, lo, hi);
    *out = x;
    return FIL_OK;
}

static int get_object(const json_t *obj, const char *key, json_t **out, fil_error *err)
{
    json_t *v = json_object_get(obj, key);
    *out = v;
    if (v && !json_is_object(v)) {
        char text[BASE_DESCRIBE_MAX];
        base_json_describe(v, text);
        return fil_error_set(err, FIL_EINVAL, "%s: %s is not an object", key, text);
    }
    return FIL_OK;
}

#define TRY(call)                \
    do {                         \
        int rc_ = (call);        \
        if (rc_) return rc_;     \
    } while (0)

int fil_scene_limits(const json_t *lim, fil_scene *sc, fil_error *err)
{
    static const char *const keys[] = {"wall_s", "steps", NULL};
    if (!json_is_object(lim)) {
        char text[BASE_DESCRIBE_MAX];
        base_json_describe(lim, text);
        return fil_error_set(err, FIL_EINVAL, "limits: %s is not an object", text);
    }
    TRY(base_json_keys(lim, "limits", keys, err));
    TRY(get_number(lim, "limits", "wall_s", 0, 0.0, 1e9, 0, &sc->max_wall_s, err));
    return get_int(lim, "limits", "steps", 0, 0, 0x7fffffffffffL, &sc->max_steps, err);
}

static int parse_force(const json_t *v, fil_force_schedule *f, fil_error *err)
{
    if (json_is_number(v)) {
        json_t *wrap = json_pack("{sO}", "force", (json_t *)v);
        int rc = get_number(wrap, "", "force", 1, 0.0, 1e7, 0, &f->force[0], err);
        json_decref(wrap);
        f->n = 1;
        f->t_start[0] = 0.0;
        return rc;
    }
    if (!json_is_array(v) || json_array_size(v) == 0 || json_array_size(v) > FIL_MAX_PHASES) {
        char text[BASE_DESCRIBE_MAX];
        base_json_describe(v, text);
        return fil_error_set(err, FIL_EINVAL,
                             "force: %s is neither a number nor a list of 1 to %d {\"t\", \"F\"} phases",
                             text, FIL_MAX_PHASES);
    }
    static const char *const keys[] = {"t", "F", NULL};
    f->n = (int)json_array_size(v);
    for (int i = 0; i < f->n; i++) {
        char path[32];
        snprintf(path, sizeof path, "force[%d]", i);
        json_t *ph = json_array_get(v, (size_t)i);
        if (!json_is_object(ph))
            return fil_error_set(err, FIL_EINVAL, "%s: not an object {\"t\", \"F\"}", path);
        TRY(base_json_keys(ph, path, keys, err));
        TRY(get_number(ph, path, "t", 1, 0.0, 1e6, 0, &f->t_start[i], err));
        TRY(get_number(ph, path, "F", 1, 0.0, 1e7, 0, &f->force[i], err));
        if (i == 0 && f->t_start[0] != 0.0)
            return fil_error_set(err, FIL_EINVAL, "force[0].t: %g must be 0", f->t_start[0]);
        if (i > 0 && f->t_start[i] <= f->t_start[i - 1])
            return fil_error_set(err, FIL_EINVAL, "%s.t: %g is not after the previous phase",
                                 path, f->t_start[i]);
    }
    return FIL_OK;
}

static int parse_initial(const json_t *v, fil_initial *in, fil_error *err)
{
    /* the fields each shape admits */
    static const char *const keys[FIL_NSHAPES][8] = {
        [FIL_SHAPE_STRAIGHT] = {"shape", "noise", "noise_modes", NULL},
        [FIL_SHAPE_SINE] = {"shape", "mode", "amplitude", "skew", "noise", "noise_modes", NULL},
        [FIL_SHAPE_WAVENUMBER] = {"shape", "k", "amplitude", "noise", "noise_modes", NULL},
        [FIL_SHAPE_BEAM_MODE] = {"shape", "mode", "amplitude", "noise", "noise_modes", NULL},
        [FIL_SHAPE_HAIRPIN] = {"shape", "gap", "fold", NULL},
        [FIL_SHAPE_FILE] = {"shape", "path", NULL},
    };
    if (!json_is_object(v)) return fil_error_set(err, FIL_EINVAL, "initial: not an object");
    json_t *sh = json_object_get(v, "shape");
    if (!json_is_string(sh))
        return fil_error_set(err, FIL_EINVAL, "initial.shape: missing or not a string");
    const char *name = json_string_value(sh);
    int which = base_name_find(shape_names, FIL_NSHAPES, name);
    if (which < 0) {
        char list[256] = "";
        for (size_t i = 0, n = 0; i < FIL_NSHAPES && n < sizeof list; i++)
            n += (size_t)snprintf(list + n, sizeof list - n, "%s%s", i ? ", " : "", shape_names[i]);
        return fil_error_set(err, FIL_EINVAL, "initial.shape: \"%s\" is not one of %s", name,
                             list);
    }
    in->shape = (enum fil_shape)which;
    TRY(base_json_keys(v, "initial", keys[which], err));
    long mode = 1, nm = in->noise_modes;
    int needs_mode = in->shape == FIL_SHAPE_SINE || in->shape == FIL_SHAPE_BEAM_MODE;
    int needs_amp = needs_mode || in->shape == FIL_SHAPE_WAVENUMBER;
    TRY(get_int(v, "initial", "mode", needs_mode, 1, 1000, &mode, err));
    in->mode = (int)mode;
    TRY(get_number(v, "initial", "amplitude", needs_amp, -1.0, 1.0, 0, &in->amplitude, err));
    TRY(get_number(v, "initial", "skew", 0, -100.0, 100.0, 0, &in->skew, err));
    TRY(get_number(v, "initial", "k", in->shape == FIL_SHAPE_WAVENUMBER, 0.0, 1e4, 1, &in->k, err));
    TRY(get_number(v, "initial", "gap", 0, 0.0, 0.5, 1, &in->gap, err));
    TRY(get_number(v, "initial", "fold", 0, 0.0, 1.0, 1, &in->fold, err));
    TRY(get_number(v, "initial", "noise", 0, 0.0, 0.5, 0, &in->noise, err));
    TRY(get_int(v, "initial", "noise_modes", 0, 1, FIL_MAX_NOISE_MODES, &nm, err));
    in->noise_modes = (int)nm;
    if (in->shape == FIL_SHAPE_FILE) {
        json_t *p = json_object_get(v, "path");
        if (!json_is_string(p) || !*json_string_value(p))
            return fil_error_set(err, FIL_EINVAL, "initial.path: missing or not a string");
        if (strlen(json_string_value(p)) >= FIL_PATH_MAX)
            return fil_error_set(err, FIL_EINVAL, "initial.path: longer than %d characters",
                                 FIL_PATH_MAX - 1);
        snprintf(in->path, sizeof in->path, "%s", json_string_value(p));
    }
    return FIL_OK;
}

static int get_integrator(const json_t *obj, fil_scene *sc, fil_error *err)
{
    const json_t *v = json_object_get(obj, "integrator");
    sc->integrator = FIL_INTEGRATOR_IMEX;
    if (!v) return FIL_OK;
    const char *name = json_is_string(v) ? json_string_value(v) : "";
    if (!strcmp(name, "imex")) return FIL_OK;
    if (!strcmp(name, "implicit")) {
        sc->integrator = FIL_INTEGRATOR_IMPLICIT;
        return FIL_OK;
    }
    return fil_error_set(err, FIL_EINVAL,
                         "resolution.integrator: %s is neither \"imex\" nor \"implicit\"",
                         json_is_string(v) ? name : "not a string");
}

static int parse_resolution(const json_t *v, fil_scene *sc, fil_error *err)
{
    if (json_is_string(v)) return fil_preset(json_string_value(v), sc, err);
    if (!json_is_object(v))
        return fil_error_set(err, FIL_EINVAL,
                             "resolution: neither a preset name nor an object {\"M\", \"dt\"} "
                             "or {\"tol\", \"M\"}");
    long M = TOL_M;
    if (!json_object_get(v, "tol")) {
        static const char *const keys[] = {"M", "dt", NULL};
        TRY(base_json_keys(v, "resolution", keys, err));
        TRY(get_int(v, "resolution", "M", 1, 16, M_MAX, &M, err));
        TRY(get_number(v, "resolution", "dt", 1, 0.0, DT_MAX, 1, &sc->dt, err));
        fil_scene_fixed_step(sc, (int)M, sc->dt);
        return FIL_OK;
    }
    static const char *const keys[] = {"tol", "M", "dt", "integrator", NULL};
    TRY(base_json_keys(v, "resolution", keys, err));
    TRY(get_number(v, "resolution", "tol", 1, 0.0, 1e-2, 1, &sc->tol, err));
    TRY(get_int(v, "resolution", "M", 0, 16, M_MAX, &M, err));
    double dt = DT_MAX, tol = sc->tol;
    TRY(get_number(v, "resolution", "dt", 0, 0.0, DT_MAX, 1, &dt, err));
    fil_scene_fixed_step(sc, (int)M, dt);
    sc->tol = tol;
    TRY(get_integrator(v, sc, err)); /* the implicit step's beta: fil_scene_from_json */
    snprintf(sc->preset, sizeof sc->preset, "tol %g%s", sc->tol,
             sc->integrator == FIL_INTEGRATOR_IMPLICIT ? " implicit" : "");
    return FIL_OK;
}

void fil_scene_fixed_step(fil_scene *sc, int M, double dt)
{
    snprintf(sc->preset, sizeof sc->preset, "custom");
    sc->M = M;
    sc->dt = dt;
    sc->tol = 0.0;
    sc->integrator = FIL_INTEGRATOR_IMEX;
    sc->contact_barrier = 0; /* the IMEX step's contact (fil_preset) */
    sc->beta = BETA_DT / dt;
    sc->refine = REFINE;
    sc->contact_step = CONTACT_STEP_SAFE;
    sc->tension_implicit = 1;
}

/* Refuses scenes outside the model: a fastest wavelength 2 pi/k* shorter than
 * four filament diameters (k* epsilon > pi/4), where the lobes would be
 * thinner than the filament (Omega = 1e5 at epsilon = 0.01 tore at first
 * contact). Refuses grids that cannot hold what the scene will do: the unstable band of
 * eq. dispersion (k up to k_hi; at least 16 stations per shortest unstable
 * wavelength, M >= 2.5 k_hi) and, when the filament will fold (Omega above
 * Omega_c at F = 0) with contact on, the contact radius (h <= epsilon).
 * Coarser grids tore the filament at first contact (M = 50 at Omega = 2500)
 * or before it (M = 200 at Omega = 1e5). */
static int check_resolution(const fil_scene *sc, fil_error *err)
{
    fil_linear lin;
    if (sc->omega <= 0 || fil_linear_analyse(sc->omega, 0.0, &lin, NULL) != FIL_OK || !lin.unstable)
        return FIL_OK;
    if (lin.k_star * sc->epsilon > M_PI / 4)
        return fil_error_set(err, FIL_EINVAL,
                             "omega: %g folds at wavelength 2 pi/k* = %.3g, within 4 filament "
                             "diameters (epsilon = %g): outside the slender-filament model; "
                             "lower omega or epsilon",
                             sc->omega, 2 * M_PI / lin.k_star, sc->epsilon);
    double need = ceil(2.5 * lin.k_hi);
    if (sc->M < need)
        return fil_error_set(err, FIL_EINVAL,
                             "resolution.M: %d cannot resolve the unstable band of omega = %g "
                             "(k up to %.4g): M >= %.0f needed",
                             sc->M, sc->omega, lin.k_hi, need);
    if (sc->contact && 1.0 / sc->M > sc->epsilon * (1 + 1e-12))
        return fil_error_set(err, FIL_EINVAL,
                             "resolution.M: %d is coarser than the contact radius epsilon = %g "
                             "(h = %g): M >= %.0f needed",
                             sc->M, sc->epsilon, 1.0 / sc->M, ceil(1.0 / sc->epsilon));
    return FIL_OK;
}

/* A boolean field of obj (at path, "" the root) into *flag (1 or 0),
 * unchanged when the field is absent. */
static int get_bool(const json_t *obj, const char *path, const char *key, int *flag,
                    fil_error *err)
{
    json_t *v = json_object_get(obj, key);
    if (!v) return FIL_OK;
    if (!json_is_boolean(v))
        return fil_error_set(err, FIL_EINVAL, "%s%s%s: not true or false", path, *path ? "." : "",
                             key);
    *flag = json_is_true(v);
    return FIL_OK;
}

/* A field that is one of two words: *which is 0 for words[0], 1 for
 * words[1], unchanged when the field is absent. */
static int get_word(const json_t *obj, const char *key, const char *const words[2], int *which,
                    fil_error *err)
{
    json_t *v = json_object_get(obj, key);
    if (!v) return FIL_OK;
    const char *s = json_is_string(v) ? json_string_value(v) : NULL;
    for (int i = 0; s && i < 2; i++)
        if (!strcmp(s, words[i])) {
            *which = i;
            return FIL_OK;
        }
    if (!s) return fil_error_set(err, FIL_EINVAL, "%s: not a string; must be \"%s\" or \"%s\"",
                                 key, words[0], words[1]);
    return fil_error_set(err, FIL_EINVAL, "%s: \"%s\"; must be \"%s\" or \"%s\"", key, s,
                         words[0], words[1]);
}

/* The equilibrium object: the rest stop and its probe. */
static int parse_equilibrium(const json_t *eq, fil_scene *sc, fil_error *err)
{
    /* tol is a length since the rest stop became relative: the absolute
     * shape rates of older scenes (10) are out of its range, and said so */
    static const char *const ekeys[] = {"tol", "probe", "window", "spectrum", NULL};
    TRY(base_json_keys(eq, "equilibrium", ekeys, err));
    sc->equilibrium_tol = FIL_REST_TOL;
    TRY(get_number(eq, "equilibrium", "tol", 0, 0.0, 0.1, 1, &sc->equilibrium_tol, err));
    TRY(get_number(eq, "equilibrium", "probe", 0, 0.0, 0.01, 0, &sc->equilibrium_probe, err));
    TRY(get_number(eq, "equilibrium", "window", 0, 0.0, 1e-2, 1, &sc->equilibrium_window, err));
    TRY(get_bool(eq, "equilibrium", "spectrum", &sc->equilibrium_spectrum, err));
    /* the rest test runs at trace points: a shorter window would be the
     * trace interval without saying so */
    if (json_object_get(eq, "window") && sc->equilibrium_window < fil_scene_trace_interval(sc))
        return fil_error_set(err, FIL_EINVAL,
                             "equilibrium.window: %g is shorter than the trace interval %g "
                             "(output.every/10, at most t_end/1000), at which the rest test "
                             "runs; set output.every to 10 windows or less",
                             sc->equilibrium_window, fil_scene_trace_interval(sc));
    return FIL_OK;
}

/* The near-contact model's keys (docs/scene.md). */
static int parse_contact(const json_t *root, fil_scene *sc, fil_error *err)
{
    TRY(get_bool(root, "", "contact", &sc->contact, err));
    static const char *const partners[] = {"nearest", "both_sides"};
    TRY(get_word(root, "contact_partners", partners, &sc->contact_both_sides, err));
    /* The barrier is the implicit step's default: a force between the
     * strands with an energy, converged in its width, at 1.2 times the
     * rule's CPU time on the default sweep (docs/model.md, "Why the
     * barrier is the default"). The IMEX step (the paper preset) keeps
     * appendix A's rule, which is all it can take. */
    sc->contact_barrier = sc->integrator == FIL_INTEGRATOR_IMPLICIT;
    static const char *const contact_forces[] = {"rule", "barrier"};
    TRY(get_word(root, "contact_force", contact_forces, &sc->contact_barrier, err));
    TRY(get_number(root, "", "contact_width", 0, 0.0, 2.0, 1, &sc->contact_width, err));
    TRY(get_number(root, "", "contact_drag", 0, 0.0, 1e3, 0, &sc->contact_drag, err));
    return FIL_OK;
}

/* What the contact model asks of the rest of the scene, once it is read. */
static int check_contact(const json_t *root, const fil_scene *sc, fil_error *err)
{
    if (sc->contact_both_sides && sc->integrator != FIL_INTEGRATOR_IMPLICIT)
        return fil_error_set(err, FIL_EINVAL, "contact_partners: \"both_sides\" needs the "
                             "implicit integrator (resolution %s is the IMEX step's)", sc->preset);
    if (sc->contact_barrier && sc->integrator != FIL_INTEGRATOR_IMPLICIT)
        return fil_error_set(err, FIL_EINVAL, "contact_force: \"barrier\" needs the implicit "
                             "integrator (resolution %s is the IMEX step's)", sc->preset);
    if (json_object_get(root, "contact_width") && !sc->contact_barrier)
        return fil_error_set(err, FIL_EINVAL, "contact_width: %g is the barrier's width, and "
                             "contact_force is \"rule\"", sc->contact_width);
    if (json_object_get(root, "contact_drag") && !sc->contact_barrier)
        return fil_error_set(err, FIL_EINVAL, "contact_drag: %g is a drag between the barrier's "
                             "tubes, and contact_force is \"rule\"", sc->contact_drag);
    if (sc->contact_both_sides && !sc->contact)
        return fil_error_set(err, FIL_EINVAL, "contact_partners: \"both_sides\" with contact "
                             "false");
    return FIL_OK;
}

/* What a temperature asks of the rest of the scene (docs/model.md, "Thermal
 * noise"): the implicit step, whose tension and contact project the random
 * force as they do every force, at the fixed step resolution.dt (an error
 * control that refuses steps after seeing their noise biases the
 * ensemble); a contact with an energy or none, since the rule has no
 * Boltzmann distribution to converge to; and no rest stop, as a thermal
 * state never rests. */
static int check_thermal(const json_t *root, const fil_scene *sc, fil_error *err)
{
    if (sc->kT == 0.0) {
        if (json_object_get(root, "replica"))
            return fil_error_set(err, FIL_EINVAL, "replica: %ld is a thermal trajectory's, and kT "
                                 "is 0", sc->replica);
        return FIL_OK;
    }
    const json_t *res = json_object_get(root, "resolution");
    if (sc->integrator != FIL_INTEGRATOR_IMPLICIT || !json_is_object(res) ||
        !json_object_get(res, "dt"))
        return fil_error_set(err, FIL_EINVAL, "kT: %g needs the implicit step at a fixed step, "
                             "resolution {\"tol\", \"M\", \"dt\", \"integrator\": \"implicit\"} "
                             "(resolution %s)", sc->kT, sc->preset);
    if (sc->contact && !sc->contact_barrier)
        return fil_error_set(err, FIL_EINVAL, "kT: %g with contact_force \"rule\", which has no "
                             "energy: set contact_force \"barrier\" or contact false", sc->kT);
    if (sc->equilibrium_tol > 0)
        return fil_error_set(err, FIL_EINVAL, "kT: %g with an equilibrium object: a thermal "
                             "state never rests", sc->kT);
    return FIL_OK;
}

int fil_scene_from_json(const json_t *root, fil_scene *sc, fil_error *err)
{
    fil_scene_defaults(sc);
    if (!json_is_object(root)) return fil_error_set(err, FIL_EINVAL, "scene: not a JSON object");
    static const char *const keys[] = {"omega",  "force",  "delta",      "epsilon", "p",
                                       "beta",   "kernel_domain", "initial", "resolution",
                                       "t_end",  "output", "seed",       "limits",  "contact",
                                       "equilibrium", "tension", "refine", "refine_bends",
                                       "contact_step", "contact_partners", "contact_force", "contact_width",
                                       "contact_drag", "kT", "replica", "comment", NULL};
    TRY(base_json_keys(root, "", keys, err));
    TRY(get_number(root, "", "omega", 1, 0.0, 1e6, 0, &sc->omega, err));
    json_t *f = json_object_get(root, "force");
    if (f) TRY(parse_force(f, &sc->force, err));
    TRY(get_number(root, "", "delta", 0, 0.0, 0.25, 1, &sc->delta, err));
    TRY(get_number(root, "", "epsilon", 0, 0.0, 0.25, 1, &sc->epsilon, err));
    TRY(get_number(root, "", "p", 0, 0.0, 64.0, 1, &sc->p, err));
    static const char *const domains[] = {"tangent", "unit"}, *const tensions[] = {"explicit",
                                                                                   "implicit"};
    int domain = sc->kernel_domain == FIL_KERNEL_UNIT;
    TRY(get_word(root, "kernel_domain", domains, &domain, err));
    sc->kernel_domain = domain ? FIL_KERNEL_UNIT : FIL_KERNEL_TANGENT;
    json_t *in = json_object_get(root, "initial");
    if (!in) return fil_error_set(err, FIL_EINVAL, "initial: missing (required)");
    TRY(parse_initial(in, &sc->initial, err));
    json_t *res = json_object_get(root, "resolution");
    if (res) TRY(parse_resolution(res, sc, err));
    const int beta_given = json_object_get(root, "beta") != NULL;
    if (sc->tol > 0 && beta_given && sc->integrator != FIL_INTEGRATOR_IMPLICIT)
        return fil_error_set(err, FIL_EINVAL,
                             "beta: not with an error tolerance and the IMEX step (resolution %s: "
                             "its beta is %g/dt, dt its largest step)",
                             sc->preset, BETA_DT);
    TRY(get_number(root, "", "beta", 0, 0.0, 1e16, 0, &sc->beta, err));
    TRY(get_word(root, "tension", tensions, &sc->tension_implicit, err));
    TRY(get_number(root, "", "refine", 0, 0.0, 16.0, 0, &sc->refine, err));
    TRY(get_number(root, "", "contact_step", 0, 0.0, 1.0, 1, &sc->contact_step, err));
    TRY(get_number(root, "", "t_end", 1, 0.0, 1e3, 1, &sc->t_end, err));
    json_t *out, *lim, *eq;
    TRY(get_object(root, "output", &out, err));
    if (out) {
        static const char *const okeys[] = {"every", NULL};
        TRY(base_json_keys(out, "output", okeys, err));
        TRY(get_number(out, "output", "every", 0, 0.0, 1e3, 0, &sc->output_every, err));
    }
    TRY(get_int(root, "", "seed", 0, 0, 0x7fffffffL, &sc->seed, err));
    TRY(get_number(root, "", "kT", 0, 0.0, 1e6, 0, &sc->kT, err));
    TRY(get_int(root, "", "replica", 0, 0, 0x7fffffffL, &sc->replica, err));
    if ((lim = json_object_get(root, "limits"))) TRY(fil_scene_limits(lim, sc, err));
    TRY(get_bool(root, "", "refine_bends", &sc->refine_bends, err));
    TRY(parse_contact(root, sc, err));
    TRY(get_object(root, "equilibrium", &eq, err));
    if (eq) TRY(parse_equilibrium(eq, sc, err));
    if (sc->epsilon < 0.0) sc->epsilon = sc->delta;
    /* the implicit step's penalty, once omega and epsilon are known, for
     * its presets and {"tol", "integrator": "implicit"} alike, unless the
     * scene sets it (the long filaments: docs/model.md, "A strand between
     * two others") */
    if (sc->integrator == FIL_INTEGRATOR_IMPLICIT && !beta_given)
        sc->beta = fmax(IMPLICIT_BETA, IMPLICIT_BETA_SCALE * sc->omega / (sc->epsilon * sc->epsilon));
    TRY(check_resolution(sc, err));
    TRY(check_contact(root, sc, err));
    TRY(check_thermal(root, sc, err));
    if (fil_scene_contact_M(sc) > M_MAX)
        return fil_error_set(err, FIL_EINVAL,
                             "refine: %g stations per epsilon = %g needs M = %d in contact, above "
                             "%d; lower refine or raise epsilon",
                             sc->refine, sc->epsilon, fil_scene_contact_M(sc), M_MAX);
    if (sc->integrator == FIL_INTEGRATOR_IMEX && sc->beta * sc->dt > 0.5)
        return fil_error_set(err, FIL_EINVAL,
                             "beta: %g with dt %g exceeds the explicit penalty's limit beta dt <= 0.5",
                             sc->beta, sc->dt);
    return FIL_OK;
}

int fil_scene_load(const char *path, fil_scene *sc, char **text, fil_error *err)
{
    if (text) *text = NULL;
    json_error_t jerr;
    json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &jerr);
    if (!root)
        return fil_error_set(err, FIL_EINVAL, "%s:%d:%d: %s", path, jerr.line, jerr.column,
                             jerr.text);
    int rc = fil_scene_from_json(root, sc, err);
    if (rc) base_error_prefix(err, rc, "%s", path);
    else if (text && !(*text = json_dumps(root, JSON_SORT_KEYS | JSON_COMPACT |
                                                    JSON_REAL_PRECISION(17))))
        rc = fil_error_set(err, FIL_ENOMEM, "%s: out of memory for its text", path);
    json_decref(root);
    return rc;
}
