/* What libdfp.so exports: the library is compiled with -fvisibility=hidden,
 * and DFP_EXPORT marks the public API (the C functions of <dfp/dfp.h>, the
 * C++ types of <dfp/planner.h>, <dfp/scene.h>, <dfp/config.h>,
 * <dfp/error.h>, <dfp/realtime.h>). C and C++. */
#ifndef DFP_EXPORT_H
#define DFP_EXPORT_H

#if defined(__GNUC__) || defined(__clang__)
#define DFP_EXPORT __attribute__((visibility("default")))
#else
#define DFP_EXPORT
#endif

#endif
