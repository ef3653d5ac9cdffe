// The benchmark floors timed in C++ (floors.cpp).
#pragma once

#include <nanobind/nanobind.h>

/// Adds pusupu._core.constraint_dynamics_seconds and rnea_seconds to the module.
void bind_floors(nanobind::module_ &m);
