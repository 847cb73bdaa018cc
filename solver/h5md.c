/* Writing run files in the H5MD 1.1 layout (docs/runfile.md); positions.c
 * reads their positions back. */
#include "fil_internal.h"

#include <hdf5.h>
#include <math.h>
#include <stdlib.h>
#include <errno.h>
#include <sys/stat.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

/* A dataset of the run file: a time series chunked one element of its
 * leading index at a time, whole otherwise. */
static herr_t put_dataset(hid_t loc, const char *name, hid_t type, int rank, const hsize_t *dims,
                          const void *data)
{
    return base_h5_put_dataset(loc, name, type, type, rank, dims, rank > 1 ? 1 : 0, data);
}

static herr_t put_string(hid_t loc, const char *name, const char *value)
{
    return base_h5_put_string(loc, ".", name, value);
}

static herr_t put_attr(hid_t loc, const char *name, hid_t type, hsize_t n, const void *value)
{
    hid_t space = n == 1 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &n, NULL);
    hid_t a = H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    herr_t st = a < 0 ? -1 : H5Awrite(a, type, value);
    if (a >= 0) H5Aclose(a);
    H5Sclose(space);
    return st;
}

static herr_t put_double(hid_t loc, const char *name, double v)
{
    return put_attr(loc, name, H5T_NATIVE_DOUBLE, 1, &v);
}

/* An H5MD time series element: group with step, time, value. */
static herr_t put_series(hid_t parent, const char *name, size_t n, const long *step,
                         const double *t, int rank, const hsize_t *vdims, const double *value,
                         const char *unit)
{
    hid_t g = H5Gcreate2(parent, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) return -1;
    hsize_t dn = n;
    herr_t st = put_dataset(g, "step", H5T_NATIVE_LONG, 1, &dn, step);
    st |= put_dataset(g, "time", H5T_NATIVE_DOUBLE, 1, &dn, t);
    st |= put_dataset(g, "value", H5T_NATIVE_DOUBLE, rank, vdims, value);
    st |= base_h5_put_string(g, "value", "unit", unit);
    H5Gclose(g);
    return st;
}

static herr_t write_parameters(hid_t file, const fil_scene *sc, const char *scene_json,
                               const fil_result *r)
{
    hid_t g = H5Gcreate2(file, "parameters", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (g < 0) return -1;
    herr_t st = put_double(g, "omega", sc->omega);
    st |= put_double(g, "delta", sc->delta);
    st |= put_double(g, "epsilon", sc->epsilon);
    st |= put_double(g, "p", sc->p);
    st |= put_double(g, "beta", sc->beta);
    st |= put_double(g, "dt", sc->dt);
    st |= put_double(g, "t_end", sc->t_end);
    st |= put_double(g, "output_every", sc->output_every);
    int M = sc->M;
    st |= put_attr(g, "M", H5T_NATIVE_INT, 1, &M);
    st |= put_double(g, "refine", sc->refine);
    st |= put_double(g, "contact_step", sc->contact_step);
    int M_contact = fil_scene_contact_M(sc);
    st |= put_attr(g, "M_contact", H5T_NATIVE_INT, 1, &M_contact);
    int M_finest = fil_scene_finest_M(sc);
    st |= put_attr(g, "M_finest", H5T_NATIVE_INT, 1, &M_finest);
    st |= put_attr(g, "seed", H5T_NATIVE_LONG, 1, &sc->seed);
    st |= put_attr(g, "force_t_start", H5T_NATIVE_DOUBLE, (hsize_t)sc->force.n, sc->force.t_start);
    st |= put_attr(g, "force", H5T_NATIVE_DOUBLE, (hsize_t)sc->force.n, sc->force.force);
    st |= put_string(g, "kernel_domain", sc->kernel_domain == FIL_KERNEL_UNIT ? "unit" : "tangent");
    st |= put_string(g, "preset", sc->preset);
    st |= put_string(g, "initial_shape", fil_shape_name(sc->initial.shape));
    st |= put_string(g, "scene", scene_json ? scene_json : "");
    st |= put_string(g, "code_version", fil_version());
    st |= put_string(g, "status", fil_status_name(r->status));
    st |= put_string(g, "reason", r->reason);
    st |= put_double(g, "wall_s", r->wall_s);
    st |= put_double(g, "max_stretch", r->max_stretch);
    st |= put_string(g, "contact_force", sc->contact_barrier ? "barrier" : "rule");
    st |= put_double(g, "contact_width", sc->contact_barrier ? sc->contact_width : NAN);
    st |= put_double(g, "contact_drag", sc->contact_barrier ? sc->contact_drag : NAN);
    st |= put_attr(g, "energy_rises", H5T_NATIVE_LONG, 1, &r->energy_rises);
    st |= put_attr(g, "energy_checked", H5T_NATIVE_LONG, 1, &r->energy_checked);
    st |= put_double(g, "energy_rise_max", r->energy_rise_max);
    st |= put_double(g, "energy_rise_sum", r->energy_rise_sum);
    st |= put_attr(g, "newton_failures", H5T_NATIVE_LONG, 1, &r->newton_failures);
    st |= put_double(g, "equilibrium_tol", sc->equilibrium_tol);
    st |= put_double(g, "equilibrium_probe", sc->equilibrium_probe);
    st |= put_double(g, "equilibrium_window", sc->equilibrium_window);
    st |= put_double(g, "t_rest", r->t_rest);
    st |= put_attr(g, "probes", H5T_NATIVE_LONG, 1, &r->n_probes);
    st |= put_attr(g, "escapes", H5T_NATIVE_LONG, 1, &r->n_escapes);
    if (sc->equilibrium_spectrum) { /* docs/spectrum.md */
        st |= put_double(g, "growth", r->growth);
        st |= put_attr(g, "unstable", H5T_NATIVE_LONG, 1, &r->unstable);
        st |= put_attr(g, "saddles", H5T_NATIVE_LONG, 1, &r->n_saddles);
    }
    H5Gclose(g);
    return st;
}

static herr_t write_file(hid_t file, const fil_scene *sc, const char *scene_json,
                         const fil_result *r)
{
    herr_t st = 0;
    hid_t h5md = H5Gcreate2(file, "h5md", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    int version[2] = {1, 1};
    st |= put_attr(h5md, "version", H5T_NATIVE_INT, 2, version);
    hid_t author = H5Gcreate2(h5md, "author", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    st |= put_string(author, "name", "filament");
    H5Gclose(author);
    hid_t creator = H5Gcreate2(h5md, "creator", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    st |= put_string(creator, "name", "filament (floating-filament self-folding solver)");
    st |= put_string(creator, "version", fil_version());
    H5Gclose(creator);
    H5Gclose(h5md);

    const hsize_t ns = r->n_snap, nst = r->M + 1, nt = r->n_trace;
    hid_t parts = H5Gcreate2(file, "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    hid_t fil = H5Gcreate2(parts, "filament", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    hid_t box = H5Gcreate2(fil, "box", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    int dim = 2;
    st |= put_attr(box, "dimension", H5T_NATIVE_INT, 1, &dim);
    st |= put_string(box, "boundary", "none");
    H5Gclose(box);
    hsize_t pdims[3] = {ns, nst, 2};
    st |= put_series(fil, "position", ns, r->snap_step, r->snap_t, 3, pdims, r->snap_xy,
                     "filament length L");
    H5Gclose(fil);
    H5Gclose(parts);

    hid_t obs = H5Gcreate2(file, "observables", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    hsize_t tdims[2] = {ns, nst};
    st |= put_series(obs, "tension", ns, r->snap_step, r->snap_t, 2, tdims, r->snap_tension,
                     "B/L^2");
    st |= put_series(obs, "energy", nt, r->trace_step, r->trace_t, 1, &nt, r->trace_energy, "B/L");
    st |= put_series(obs, "energy_bending", nt, r->trace_step, r->trace_t, 1, &nt,
                     r->trace_bending, "B/L");
    st |= put_series(obs, "energy_capillary", nt, r->trace_step, r->trace_t, 1, &nt,
                     r->trace_capillary, "B/L");
    st |= put_series(obs, "stretch", nt, r->trace_step, r->trace_t, 1, &nt, r->trace_stretch, "1");
    st |= put_series(obs, "dt", nt, r->trace_step, r->trace_t, 1, &nt, r->trace_dt,
                     "zeta L^4/B");
    if (r->n_events) {
        hid_t log = H5Gcreate2(obs, "adaptivity", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        hsize_t ne = r->n_events;
        st |= put_dataset(log, "time", H5T_NATIVE_DOUBLE, 1, &ne, r->event_t);
        st |= put_dataset(log, "dt", H5T_NATIVE_DOUBLE, 1, &ne, r->event_dt);
        st |= put_dataset(log, "M", H5T_NATIVE_LONG, 1, &ne, r->event_M);
        H5Gclose(log);
    }
    if (r->n_probe_log) {
        hid_t log = H5Gcreate2(obs, "probes", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        hsize_t np = r->n_probe_log;
        st |= put_dataset(log, "time", H5T_NATIVE_DOUBLE, 1, &np, r->probe_t);
        st |= put_dataset(log, "duration", H5T_NATIVE_DOUBLE, 1, &np, r->probe_duration);
        st |= put_dataset(log, "amplitude", H5T_NATIVE_DOUBLE, 1, &np, r->probe_amplitude);
        st |= put_dataset(log, "distance", H5T_NATIVE_DOUBLE, 1, &np, r->probe_distance);
        st |= put_dataset(log, "outcome", H5T_NATIVE_INT, 1, &np, r->probe_outcome);
        H5Gclose(log);
    }
    H5Gclose(obs);
    st |= write_parameters(file, sc, scene_json, r);
    if (r->checkpoint && fil_checkpoint_put_h5(file, r->checkpoint) < 0) st = -1;
    return st;
}

int fil_check_output(const char *path, int force, fil_error *err)
{
    if (!*path) return fil_error_set(err, FIL_EINVAL, "-o: an empty path");
    char dir[FIL_PATH_MAX];
    if (strlen(path) >= sizeof dir)
        return fil_error_set(err, FIL_EINVAL, "%.60s...: longer than %zu characters", path,
                             sizeof dir - 1);
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (!slash) snprintf(dir, sizeof dir, ".");
    else if (slash == dir) slash[1] = '\0'; /* "/name" is in "/" */
    else *slash = '\0';
    struct stat sb;
    if (stat(dir, &sb))
        return fil_error_set(err, FIL_EINVAL, "%s: its folder %s %s", path, dir,
                             errno == ENOENT ? "does not exist" : strerror(errno));
    if (!S_ISDIR(sb.st_mode))
        return fil_error_set(err, FIL_EINVAL, "%s: %s is not a folder", path, dir);
    if (access(dir, W_OK | X_OK))
        return fil_error_set(err, FIL_EINVAL, "%s: its folder %s is not writable (%s)", path,
                             dir, strerror(errno));
    if (stat(path, &sb) == 0) {
        if (S_ISDIR(sb.st_mode)) return fil_error_set(err, FIL_EINVAL, "%s: is a folder", path);
        if (!force)
            return fil_error_set(err, FIL_EINVAL, "%s: exists (use --force to overwrite)", path);
    } else if (errno != ENOENT) {
        return fil_error_set(err, FIL_EINVAL, "%s: %s", path, strerror(errno));
    }
    return FIL_OK;
}

int fil_write_run(const char *path, const fil_scene *sc, const char *scene_json,
                  const fil_result *r, int overwrite, fil_error *err)
{
    if (!overwrite && access(path, F_OK) == 0)
        return fil_error_set(err, FIL_EINVAL, "%s: exists (use --force to overwrite)", path);
    char tmp[FIL_PATH_MAX + 32];
    snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
    /* failures are reported in err */
    base_h5_printer printer;
    base_h5_quiet(&printer);
    hid_t file = H5Fcreate(tmp, H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    herr_t st = file < 0 ? -1 : write_file(file, sc, scene_json, r);
    if (file >= 0) st |= H5Fclose(file);
    base_h5_restore(&printer);
    if (file < 0) return fil_error_set(err, FIL_EIO, "%s: cannot create the run file", tmp);
    if (st < 0) {
        remove(tmp);
        return fil_error_set(err, FIL_EIO, "%s: writing the run file failed", path);
    }
    if (rename(tmp, path) != 0) {
        int e = errno;
        remove(tmp);
        return fil_error_set(err, FIL_EIO, "%s: cannot rename the run file into place (%s)",
                             path, strerror(e));
    }
    return FIL_OK;
}

/* The core driver without a backing store keeps the file in memory. */
#define IMAGE_INCREMENT (1 << 20)

static int run_image(const fil_scene *sc, const char *scene_json, const fil_result *r,
                     void **image, size_t *len, fil_error *err)
{
    hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_fapl_core(fapl, IMAGE_INCREMENT, 0);
    hid_t file = H5Fcreate("run-image.h5", H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
    H5Pclose(fapl);
    if (file < 0) return fil_error_set(err, FIL_EIO, "run file image: cannot create");
    herr_t st = write_file(file, sc, scene_json, r);
    if (st >= 0) st = H5Fflush(file, H5F_SCOPE_GLOBAL);
    ssize_t n = st < 0 ? -1 : H5Fget_file_image(file, NULL, 0);
    void *buf = n > 0 ? malloc((size_t)n) : NULL;
    if (buf && H5Fget_file_image(file, buf, (size_t)n) != n) {
        free(buf);
        buf = NULL;
    }
    H5Fclose(file);
    if (!buf) return fil_error_set(err, n > 0 ? FIL_ENOMEM : FIL_EIO, "run file image: %s",
                                   n > 0 ? "out of memory" : "writing failed");
    *image = buf;
    *len = (size_t)n;
    return FIL_OK;
}

int fil_run_image(const fil_scene *sc, const char *scene_json, const fil_result *r,
                  void **image, size_t *len, fil_error *err)
{
    *image = NULL;
    *len = 0;
    base_h5_printer printer;
    base_h5_quiet(&printer);
    int rc = run_image(sc, scene_json, r, image, len, err);
    base_h5_restore(&printer);
    return rc;
}
