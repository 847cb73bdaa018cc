/* kernel.c and tree.c are built twice (Makefile; docs/performance.md,
 * "Portable builds"): for the build's instruction set, their public names
 * ending in _base, and for x86-64-v4 (AVX-512) with FIL_KERNEL_WIDE, ending
 * in _wide. kernel_pick.c gives the solver the plain names and chooses one
 * build per kernel at fil_kernel_init. Included before fil_internal.h, so
 * that its declarations take the same names. */
#ifdef FIL_KERNEL_WIDE
#define FIL_KERNEL_BUILD(name) name##_wide
#else
#define FIL_KERNEL_BUILD(name) name##_base
#endif
#define fil_kernel_c FIL_KERNEL_BUILD(fil_kernel_c)
#define fil_kernel_C FIL_KERNEL_BUILD(fil_kernel_C)
#define fil_kernel_init FIL_KERNEL_BUILD(fil_kernel_init)
#define fil_kernel_free FIL_KERNEL_BUILD(fil_kernel_free)
#define fil_kernel_apply FIL_KERNEL_BUILD(fil_kernel_apply)
#define fil_kernel_apply_direct FIL_KERNEL_BUILD(fil_kernel_apply_direct)
#define fil_kernel_log_energy FIL_KERNEL_BUILD(fil_kernel_log_energy)
#define fil_kernel_log_energy_direct FIL_KERNEL_BUILD(fil_kernel_log_energy_direct)
#define fil_kernel_used_tree FIL_KERNEL_BUILD(fil_kernel_used_tree)
#define fil_tree_new FIL_KERNEL_BUILD(fil_tree_new)
#define fil_tree_free FIL_KERNEL_BUILD(fil_tree_free)
#define fil_tree_plan FIL_KERNEL_BUILD(fil_tree_plan)
#define fil_tree_near FIL_KERNEL_BUILD(fil_tree_near)
#define fil_tree_counts FIL_KERNEL_BUILD(fil_tree_counts)
#define fil_tree_far FIL_KERNEL_BUILD(fil_tree_far)
#define fil_tree_last_used FIL_KERNEL_BUILD(fil_tree_last_used)
#define fil_tree_set_used FIL_KERNEL_BUILD(fil_tree_set_used)
