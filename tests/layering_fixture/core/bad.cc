#include "model/params.h"  // core depends on nothing
