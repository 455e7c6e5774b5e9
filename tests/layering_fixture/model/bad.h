#pragma once
#include <ceres/ceres.h>  // no Ceres in model
