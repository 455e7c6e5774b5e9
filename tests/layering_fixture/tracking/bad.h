#pragma once
#include "fitting/fit.h"  // tracking must not use fitting
