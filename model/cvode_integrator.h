// Private to model/: the SUNDIALS CVODE driver. No SUNDIALS type appears here.
#pragma once

#include <functional>
#include <vector>

#include "model/simulate.h"

namespace disc::internal {

struct CvodeCallbacks {
  // ydot = f(y); may throw (the exception is carried across CVODE and rethrown).
  std::function<void(const double* y, double* ydot)> rhs;
  std::function<void(double t, const double* y)> on_sample;   // at each requested time
  std::function<void(double t, const double* y)> on_apex;     // vy crosses 0 downwards
  std::function<void(double t, const double* y)> on_landing;  // y crosses 0 downwards (stops)
};

struct CvodeStats {
  long steps = 0, rhs_evals = 0;
  double t_end = 0;
  bool landed = false;
};

// Integrates n equations from y0 at t = 0 up to opt.t_max_s or the landing. `y_index` and
// `vy_index` select the height and vertical-velocity components. Throws IntegrationError.
CvodeStats RunCvode(int n, const double* y0, int y_index, int vy_index,
                    const IntegratorOptions& opt, const std::vector<double>& sample_times,
                    const CvodeCallbacks& cb);

}  // namespace disc::internal
