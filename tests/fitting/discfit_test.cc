#include "apps/discfit.h"

#include <gtest/gtest.h>
