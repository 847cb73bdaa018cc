/* The kernel's two builds (kernel_build.h): each kernel keeps the build it
 * was made with, since its workspace's padding and its tree's blocks are
 * that build's vector width. The wide build (x86-64-v4: eight doubles a
 * vector, 1/r by vrcp14pd and a correction) is 1.64 times the AVX2 build's
 * speed on this project's AVX-512 machine at M = 4000; the two agree within
 * 1e-12 of max |K| but not to the last bit, so records are identical across
 * nodes only where the same build runs: FIL_KERNEL=portable makes every
 * node run the base build (docs/performance.md, "Portable builds"). */
#include "fil_internal.h"

#include <stdlib.h>
#include <string.h>

#define DECLARE(s)                                                                                \
    double fil_kernel_c##s(double s_, double delta);                                             \
    double fil_kernel_C##s(double s_, double delta);                                             \
    int fil_kernel_init##s(fil_kernel *k, size_t M, double delta, enum fil_kernel_domain domain,  \
                           fil_error *err);                                                       \
    void fil_kernel_free##s(fil_kernel *k);                                                       \
    void fil_kernel_apply##s(const fil_kernel *k, const double *x, const double *y,              \
                             const double *xs, const double *ys, const double *xss,               \
                             const double *yss, double *Kx, double *Ky);                          \
    void fil_kernel_apply_direct##s(const fil_kernel *k, const double *x, const double *y,       \
                                    const double *xs, const double *ys, const double *xss,        \
                                    const double *yss, double *Kx, double *Ky);                   \
    double fil_kernel_log_energy##s(const fil_kernel *k, const double *x, const double *y,       \
                                    const double *xs, const double *ys);                          \
    double fil_kernel_log_energy_direct##s(const fil_kernel *k, const double *x, const double *y, \
                                           const double *xs, const double *ys);                   \
    int fil_kernel_used_tree##s(const fil_kernel *k);                                             \
    void fil_tree_counts##s(const fil_tree *t, double *near_pairs, double *far, double *exp_points);
DECLARE(_base)
DECLARE(_wide)

int fil_kernel_wide(void)
{
    const char *choice = getenv("FIL_KERNEL");
    if (choice && !strcmp(choice, "portable")) return 0;
    __builtin_cpu_init();
    return __builtin_cpu_supports("x86-64-v4") != 0;
}

double fil_kernel_c(double s, double delta) { return fil_kernel_c_base(s, delta); }
double fil_kernel_C(double s, double delta) { return fil_kernel_C_base(s, delta); }

int fil_kernel_init(fil_kernel *k, size_t M, double delta, enum fil_kernel_domain domain,
                    fil_error *err)
{
    k->wide = fil_kernel_wide(); /* before: a failed init frees through it */
    return k->wide ? fil_kernel_init_wide(k, M, delta, domain, err)
                   : fil_kernel_init_base(k, M, delta, domain, err);
}

void fil_kernel_free(fil_kernel *k)
{
    if (k->wide) fil_kernel_free_wide(k);
    else fil_kernel_free_base(k);
}

void fil_kernel_apply(const fil_kernel *k, const double *x, const double *y, const double *xs,
                      const double *ys, const double *xss, const double *yss, double *Kx,
                      double *Ky)
{
    (k->wide ? fil_kernel_apply_wide : fil_kernel_apply_base)(k, x, y, xs, ys, xss, yss, Kx, Ky);
}

void fil_kernel_apply_direct(const fil_kernel *k, const double *x, const double *y,
                             const double *xs, const double *ys, const double *xss,
                             const double *yss, double *Kx, double *Ky)
{
    (k->wide ? fil_kernel_apply_direct_wide : fil_kernel_apply_direct_base)(k, x, y, xs, ys, xss,
                                                                            yss, Kx, Ky);
}

double fil_kernel_log_energy(const fil_kernel *k, const double *x, const double *y,
                             const double *xs, const double *ys)
{
    return (k->wide ? fil_kernel_log_energy_wide : fil_kernel_log_energy_base)(k, x, y, xs, ys);
}

double fil_kernel_log_energy_direct(const fil_kernel *k, const double *x, const double *y,
                                    const double *xs, const double *ys)
{
    return (k->wide ? fil_kernel_log_energy_direct_wide
                    : fil_kernel_log_energy_direct_base)(k, x, y, xs, ys);
}

int fil_kernel_used_tree(const fil_kernel *k)
{
    return (k->wide ? fil_kernel_used_tree_wide : fil_kernel_used_tree_base)(k);
}

/* the plan's counts are plain fields, laid out alike in both builds */
void fil_tree_counts(const fil_tree *t, double *near_pairs, double *far, double *exp_points)
{
    fil_tree_counts_base(t, near_pairs, far, exp_points);
}
