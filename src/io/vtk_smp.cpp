// VTK's SMP layer set up for the snapshots (vtk_smp.hpp). Compiled as C++17: VTK 9.1's
// vtkSMPTools.h (Debian 12's) declares constructors with template arguments, which C++20 rejects.
#include "io/vtk_smp.hpp"

#include <cstdlib>

#include <vtkSMPTools.h>

namespace pdf {

void vtk_smp_sequential() {
  static const bool once = [] {
    if (std::getenv("VTK_SMP_BACKEND_IN_USE")) return false;  // a user's own setting stands
    // One thread for the STDThread backend too: every vtkSMPThreadLocal (one in each array's
    // range computation) builds that backend's storage, which otherwise asks
    // std::thread::hardware_concurrency, an open/read/close of /sys/devices/system/cpu/online,
    // ~22 times a snapshot (docs/performance.md, "The VTU snapshots").
    vtkSMPTools::SetBackend("STDThread");
    vtkSMPTools::Initialize(1);
    vtkSMPTools::SetBackend("Sequential");
    return true;
  }();
  (void)once;
}

}  // namespace pdf
