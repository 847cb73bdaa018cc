/* fil.h: the public API of the floating-filament solver (prefix fil_).
 *
 * Model (dimensionless, see docs/model.md and the paper's section III):
 *   x_t = -x_ssss + Omega c(s) x_s + Omega K[x](s) + (T x_s)_s      (eq. filpos)
 * for a filament x(s,t) in the plane, s in [0,1], with the tension T from
 * eq. filten and the end conditions of eqs. bcs0-bcs1. Linear theory of the
 * straight state: eq. dispersion.
 *
 * Conventions: functions return FIL_OK (0) or an error code and fill a
 * fil_error with a message; nothing here prints or exits. No globals. */
#ifndef FIL_H
#define FIL_H

#include <stddef.h>

/* ---------------------------------------------------------------- errors */

enum fil_code {
    FIL_OK = 0,
    FIL_EINVAL = 2,   /* bad input: a field or an option out of its domain */
    FIL_ENOMEM = 3,   /* allocation failed */
    FIL_EIO = 4,      /* a file could not be read or written */
    FIL_ENUMERIC = 5, /* a numerical routine (root finder, LAPACK) failed */
};

typedef struct fil_error {
    int code;       /* one of enum fil_code */
    char msg[512];  /* one line, naming the field or option and its value */
} fil_error;

/* Fills `err` (when not NULL) and returns `code`; printf-style message. */
int fil_error_set(fil_error *err, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* The code's version string (git describe at build time). */
const char *fil_version(void);

/* ------------------------------------------------ linear theory (sec. IV) */

/* g(k) = 2[1 - cos k + gamma_E + log k - k Si(k) - Ci(k)] (appendix B), the
 * projection of the nonlocal operator K on e^{iks}; g(0) = 0, g(k) < 0 for
 * k > 0. Accurate to a few ulp-scaled digits for every k >= 0 (a series is
 * used where the closed form cancels). */
double fil_linear_g(double k);

/* sigma(k) = -k^4 + k^2 (Omega - 2F)/2 + Omega g(k) (eq. dispersion). */
double fil_linear_sigma(double k, double omega, double force);

/* Large-k estimates of the paper: k* ~ sqrt(Omega - 2F)/2 (eq. ks),
 * k_max ~ sqrt(2) k*. Return 0 when Omega <= 2F. */
double fil_linear_k_star_estimate(double omega, double force);
double fil_linear_k_max_estimate(double omega, double force);

typedef struct fil_linear {
    double omega, force;
    double omega_c;      /* critical Omega at this force: smallest Omega with some sigma(k>0) > 0 */
    int unstable;        /* 1 when some k > 0 has sigma > 0 */
    double k_star;       /* most unstable wavenumber (valid when unstable) */
    double sigma_star;   /* sigma(k_star) */
    double k_lo, k_hi;   /* the unstable band: sigma > 0 on (k_lo, k_hi) */
} fil_linear;

/* Critical Omega for end force F >= 0 (Omega_c(0) = 144, Omega_c(200) = 1138). */
int fil_linear_omega_c(double force, double *omega_c, fil_error *err);

/* Everything above for one (Omega, F), Omega >= 0, F >= 0. */
int fil_linear_analyse(double omega, double force, fil_linear *out, fil_error *err);

#endif
