#include "fitting/ballistic.h"

#include <gtest/gtest.h>
