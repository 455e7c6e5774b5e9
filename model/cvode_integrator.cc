#include "model/cvode_integrator.h"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <algorithm>
#include <exception>
#include <memory>
#include <string>

#include "core/error.h"

namespace disc::internal {
namespace {

// RAII owner of every SUNDIALS object of one integration.
struct CvodeHandles {
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;
  SUNMatrix a = nullptr;
  SUNLinearSolver ls = nullptr;
  void* mem = nullptr;
  ~CvodeHandles() {
    if (mem) CVodeFree(&mem);
    if (ls) SUNLinSolFree(ls);
    if (a) SUNMatDestroy(a);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }
};

struct UserData {
  const CvodeCallbacks* cb;
  int n, y_index, vy_index;
  std::exception_ptr error;  // an exception thrown by the RHS, rethrown after CVode returns
  std::string last_message;
};

// No exception may cross the C callback (STYLE.md): catch, store, return unrecoverable.
int Rhs(realtype, N_Vector y, N_Vector ydot, void* data) {
  auto* ud = static_cast<UserData*>(data);
  try {
    ud->cb->rhs(N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
    return 0;
  } catch (...) {
    ud->error = std::current_exception();
    return -1;
  }
}

int Roots(realtype, N_Vector y, realtype* g, void* data) {
  auto* ud = static_cast<UserData*>(data);
  const double* p = N_VGetArrayPointer(y);
  g[0] = p[ud->y_index];
  g[1] = p[ud->vy_index];
  return 0;
}

void ErrHandler(int, const char* module, const char* function, char* msg, void* data) {
  auto* ud = static_cast<UserData*>(data);
  ud->last_message = std::string(module) + "." + function + ": " + msg;
}

void Check(int flag, const char* what, const UserData& ud) {
  if (flag < 0) {
    if (ud.error) std::rethrow_exception(ud.error);
    throw IntegrationError(std::string("CVODE ") + what + " failed (flag " + std::to_string(flag) +
                           ")" + (ud.last_message.empty() ? "" : ": " + ud.last_message));
  }
}

}  // namespace

CvodeStats RunCvode(int n, const double* y0, int y_index, int vy_index,
                    const IntegratorOptions& opt, const std::vector<double>& sample_times,
                    const CvodeCallbacks& cb) {
  UserData ud{&cb, n, y_index, vy_index, nullptr, ""};
  CvodeHandles h;
  if (SUNContext_Create(nullptr, &h.ctx) != 0) throw IntegrationError("SUNContext_Create failed");
  h.y = N_VNew_Serial(n, h.ctx);
  if (!h.y) throw IntegrationError("N_VNew_Serial failed");
  std::copy(y0, y0 + n, N_VGetArrayPointer(h.y));
  // Adams-Moulton with Newton iteration and a dense difference-quotient Jacobian: the flights
  // are non-stiff, and the small-spin precession (MODEL.md §14.5) is oscillatory, not stiff.
  h.mem = CVodeCreate(CV_ADAMS, h.ctx);
  if (!h.mem) throw IntegrationError("CVodeCreate failed");
  Check(CVodeSetErrHandlerFn(h.mem, ErrHandler, &ud), "SetErrHandlerFn", ud);
  Check(CVodeInit(h.mem, Rhs, 0.0, h.y), "Init", ud);
  Check(CVodeSetUserData(h.mem, &ud), "SetUserData", ud);
  Check(CVodeSStolerances(h.mem, opt.rtol, opt.atol), "SStolerances", ud);
  h.a = SUNDenseMatrix(n, n, h.ctx);
  h.ls = SUNLinSol_Dense(h.y, h.a, h.ctx);
  if (!h.a || !h.ls) throw IntegrationError("CVODE dense linear solver could not be created");
  Check(CVodeSetLinearSolver(h.mem, h.ls, h.a), "SetLinearSolver", ud);
  Check(CVodeRootInit(h.mem, 2, Roots), "RootInit", ud);
  int dirs[2] = {-1, -1};  // downward crossings of y = 0 (landing) and vy = 0 (apex)
  Check(CVodeSetRootDirection(h.mem, dirs), "SetRootDirection", ud);
  Check(CVodeSetNoInactiveRootWarn(h.mem), "SetNoInactiveRootWarn", ud);
  Check(CVodeSetStopTime(h.mem, opt.t_max_s), "SetStopTime", ud);
  Check(CVodeSetMaxNumSteps(h.mem, opt.max_steps), "SetMaxNumSteps", ud);

  CvodeStats st;
  std::size_t next = 0;
  while (next < sample_times.size() && sample_times[next] <= 0.0) {
    cb.on_sample(0.0, y0);  // the step budget below is for the whole flight
    ++next;
  }
  double t = 0;
  while (t < opt.t_max_s) {
    const double tout =
        next < sample_times.size() ? std::min(sample_times[next], opt.t_max_s) : opt.t_max_s;
    long used = 0;
    CVodeGetNumSteps(h.mem, &used);
    Check(CVodeSetMaxNumSteps(h.mem, std::max(1L, opt.max_steps - used)), "SetMaxNumSteps", ud);
    const int flag = CVode(h.mem, tout, h.y, &t, CV_NORMAL);
    if (flag == CV_TOO_MUCH_WORK) {
      throw IntegrationError("CVODE step budget of " + std::to_string(opt.max_steps) +
                             " steps exhausted at t = " + std::to_string(t) + " s");
    }
    Check(flag, "step", ud);
    const double* y = N_VGetArrayPointer(h.y);
    if (flag == CV_ROOT_RETURN) {
      int found[2] = {0, 0};
      Check(CVodeGetRootInfo(h.mem, found), "GetRootInfo", ud);
      if (found[1] != 0) cb.on_apex(t, y);
      if (found[0] != 0) {
        // Samples due at exactly the landing time are emitted before the landing.
        while (next < sample_times.size() && sample_times[next] <= t) {
          cb.on_sample(sample_times[next], y);
          ++next;
        }
        cb.on_landing(t, y);
        st.landed = true;
        break;
      }
      continue;
    }
    if (next < sample_times.size() && tout == sample_times[next]) {
      cb.on_sample(t, y);
      ++next;
    }
  }
  CVodeGetNumSteps(h.mem, &st.steps);
  CVodeGetNumRhsEvals(h.mem, &st.rhs_evals);
  st.t_end = t;
  return st;
}

}  // namespace disc::internal
