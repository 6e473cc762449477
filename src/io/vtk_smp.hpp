// VTK's own threads (its SMP backend, TBB in Debian's build) would compete with OpenMP's for the
// cores: a snapshot is written between solves, on one thread.
#pragma once

namespace pdf {

// VTK's SMP tools on its Sequential backend, once, unless VTK_SMP_BACKEND_IN_USE names another.
void vtk_smp_sequential();

}  // namespace pdf
