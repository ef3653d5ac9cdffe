# pusupu._core: the compiled closed-loop engine and Kane inverse dynamics (docs/core.md).
#
# Built by scikit-build-core (pyproject.toml) against the Pinocchio of the `pin` wheel: its
# site-packages/cmeel.prefix holds the headers, the CMake config and libpinocchio; the
# cmeel-eigen and cmeel-urdfdom-headers wheels complete what pinocchioConfig.cmake asks for.
cmake_minimum_required(VERSION 3.18...3.30)
project(pusupu_core LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)

# nanobind and the cmeel prefix of the Python environment the build runs in (pip's isolated
# build environment or the current venv).
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE
                COMMAND_ERROR_IS_FATAL ANY)
execute_process(COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
                OUTPUT_VARIABLE CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET COMMAND_ERROR_IS_FATAL ANY)
list(APPEND CMAKE_PREFIX_PATH ${CMEEL_PREFIX})
# CMake 3.25's FindBoost predates the wheel's Boost 1.90 (its config files are used anyway).
set(Boost_NO_WARN_NEW_VERSIONS ON)
find_package(nanobind CONFIG REQUIRED)
find_package(pinocchio 4.1.0 EXACT REQUIRED)

# One translation unit per concept (docs/core.md): the module, the engine loop and its plant
# classes, the benchmark floors, Kane; the blocks are headers the engine includes.
nanobind_add_module(_core NB_STATIC
  module.cpp engine.cpp plant.cpp pinocchio_plant.cpp floors.cpp kane.cpp)
target_link_libraries(_core PRIVATE pinocchio::pinocchio_default)
target_compile_definitions(_core PRIVATE
  PUSUPU_CXX_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")

# Runtime: the extension sits in site-packages/pusupu/, the pin wheel's libraries in
# site-packages/cmeel.prefix/lib. pusupu imports pinocchio first (which loads the same
# libpinocchio), and this relative RUNPATH finds them too; never the temporary build prefix.
set_target_properties(_core PROPERTIES
  BUILD_WITH_INSTALL_RPATH ON
  INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib")

install(TARGETS _core LIBRARY DESTINATION pusupu)
