#include "core/version.h"

#include "disc_version_generated.h"

namespace disc {

const char* Version() { return DISC_PROJECT_VERSION " (git " DISC_GIT_DESCRIBE ")"; }
const char* ProjectVersion() { return DISC_PROJECT_VERSION; }
const char* GitDescribe() { return DISC_GIT_DESCRIBE; }

}  // namespace disc
