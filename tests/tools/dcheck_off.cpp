// The NDEBUG half of dcheck_test.cpp: SERDP_DCHECK compiles to nothing.
#ifndef NDEBUG
#define NDEBUG
#endif
#include "core/error_kinds.h"

namespace serdp {
namespace {
bool Touch(bool* flag) { return *flag = true; }
}  // namespace

bool DcheckEvaluatesWithNdebug() {
  bool evaluated = false;
  SERDP_DCHECK(Touch(&evaluated) && false, "never printed");
  return evaluated;
}

}  // namespace serdp
