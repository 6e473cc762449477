// Influence (weight) functions w(|xi|) of Eq. 7-9. Dimensionless, pure, thread safe.
// Precondition: 0 < r <= delta.
#pragma once

#include <cmath>

namespace pdf {

enum class WeightKind { constant, inverse_distance, gaussian };

// constant:          w = 1
// inverse_distance:  w = delta / r
// gaussian:          w = exp(-(r / delta)^2)
inline double influence(WeightKind kind, double r, double delta) {
  switch (kind) {
    case WeightKind::constant: return 1.0;
    case WeightKind::inverse_distance: return delta / r;
    case WeightKind::gaussian: return std::exp(-(r * r) / (delta * delta));
  }
  return 1.0;
}

}  // namespace pdf
