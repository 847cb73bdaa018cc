/* fil_internal.h: the solver library's internal modules, shared between its
 * files and its tests. Not part of the public API (fil.h). */
#ifndef FIL_INTERNAL_H
#define FIL_INTERNAL_H

#include "fil.h"

#endif
