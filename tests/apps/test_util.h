// The app tests use the project's one set of test helpers (temporary folders, commands, files).
#pragma once

#include "../common/test_util.h"
