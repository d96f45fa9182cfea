// Real-time hygiene for an embedding process: keep the planner's pages in RAM.
//
//   dfp::lock_memory();   // once, early (before loading the model), needs RLIMIT_MEMLOCK or CAP_IPC_LOCK
//
// Thread pinning is the planner's business (PlannerOptions); this header holds
// what the process as a whole decides.
#pragma once

#include <dfp/export.h>

namespace dfp {

// mlockall(MCL_CURRENT | MCL_FUTURE): every page mapped now and later stays
// resident, so no plan() ever waits on a page fault to disk. Throws dfp::Error
// when the kernel refuses: EPERM (RLIMIT_MEMLOCK is 0 and the process lacks
// CAP_IPC_LOCK) or ENOMEM (the process maps more than RLIMIT_MEMLOCK allows);
// the message names RLIMIT_MEMLOCK, its current value and how to raise it.
// Do not call it in a process built with AddressSanitizer: its shadow memory
// is terabytes of reserved address space.
DFP_EXPORT void lock_memory();

// munlockall(): undoes lock_memory(). Never throws.
void unlock_memory() noexcept;

}  // namespace dfp
