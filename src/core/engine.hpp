// The compiled closed-loop engine (engine.cpp).
#pragma once

#include <nanobind/nanobind.h>

/// Adds pusupu._core.run_closed_loop to the module.
void bind_engine(nanobind::module_ &m);
