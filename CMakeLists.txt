# pinospine: optional compiled phase kernel (pinospine._kernel).
#
# The pure-Python package is always installed by scikit-build-core (wheel.packages). This file
# only adds the nanobind extension, and skips it -- with a warning, never an error -- when:
#   * PINOSPINE_NO_KERNEL is set in the environment to anything but "" or "0"
#     (or -DPINOSPINE_BUILD_KERNEL=OFF is passed),
#   * no working C++ compiler is found (e.g. CMAKE_CXX_COMPILER=/nonexistent, CXX=/nonexistent),
#   * Python development headers, nanobind or the pin wheel's pinocchio CMake config
#     (with its Eigen / urdfdom-headers / Boost / coal / OpenMP dependencies) are not found.
# A compile *error* after all of that was found still fails the build: install with
# PINOSPINE_NO_KERNEL=1 to get the pure-Python package only.
cmake_minimum_required(VERSION 3.22...3.31)
project(pinospine LANGUAGES NONE)

# The two model URDFs live at the top of the repository (urdf/) and ship inside the package;
# this runs whether or not the kernel below is built.
install(DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/urdf/" DESTINATION pinospine/urdf FILES_MATCHING PATTERN "*.urdf")

option(PINOSPINE_BUILD_KERNEL "Build the compiled phase kernel pinospine._kernel" ON)
set(PINOSPINE_KERNEL_EXTRA_FLAGS "" CACHE STRING
    "Extra compile flags for the kernel (experiments only, e.g. -march=native; not for wheels)")
if(DEFINED ENV{PINOSPINE_NO_KERNEL})
  if(NOT "$ENV{PINOSPINE_NO_KERNEL}" STREQUAL "" AND NOT "$ENV{PINOSPINE_NO_KERNEL}" STREQUAL "0")
    set(PINOSPINE_BUILD_KERNEL OFF)
  endif()
endif()

# A macro (not a function) so that return() leaves this file.
macro(pinospine_skip_kernel reason)
  message(WARNING "pinospine: the compiled kernel is NOT built (${reason}); "
                  "the pure-Python kernel will be used.")
  return()
endmacro()

if(NOT PINOSPINE_BUILD_KERNEL)
  pinospine_skip_kernel("disabled by PINOSPINE_NO_KERNEL / PINOSPINE_BUILD_KERNEL=OFF")
endif()

# ---- C++ compiler --------------------------------------------------------------------------
if(DEFINED CMAKE_CXX_COMPILER AND NOT "${CMAKE_CXX_COMPILER}" STREQUAL "")
  # check_language() trusts a preset CMAKE_CXX_COMPILER: verify it exists ourselves.
  if(IS_ABSOLUTE "${CMAKE_CXX_COMPILER}")
    set(_pinospine_cxx "${CMAKE_CXX_COMPILER}")
  else()
    find_program(_pinospine_cxx NAMES "${CMAKE_CXX_COMPILER}" NO_CACHE)
  endif()
  if(NOT _pinospine_cxx OR NOT EXISTS "${_pinospine_cxx}")
    pinospine_skip_kernel("C++ compiler '${CMAKE_CXX_COMPILER}' not found")
  endif()
endif()
include(CheckLanguage)
check_language(CXX)
if(NOT CMAKE_CXX_COMPILER)
  pinospine_skip_kernel("no working C++ compiler found")
endif()
enable_language(CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

# ---- Python + nanobind -----------------------------------------------------------------------
find_package(Python 3.10 COMPONENTS Interpreter Development.Module QUIET)
if(NOT Python_FOUND)
  pinospine_skip_kernel("Python interpreter or development headers (Python.h) not found")
endif()
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_VARIABLE _pinospine_nb_dir OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE _pinospine_rc ERROR_QUIET)
if(_pinospine_rc EQUAL 0)
  list(APPEND CMAKE_PREFIX_PATH "${_pinospine_nb_dir}")
endif()
find_package(nanobind CONFIG QUIET)
if(NOT nanobind_FOUND)
  pinospine_skip_kernel("nanobind not found")
endif()

# ---- pinocchio from the pin / libpinocchio wheel ------------------------------------------------
# The wheel installs <site-packages>/cmeel.prefix/{include,lib,lib/cmake/pinocchio}; Eigen comes
# from cmeel-eigen and urdfdom headers from cmeel-urdfdom-headers in the same prefix.
set(PINOSPINE_PINOCCHIO_PREFIX "" CACHE PATH
    "cmeel.prefix holding pinocchio (default: the one of the libpinocchio distribution)")
if(NOT PINOSPINE_PINOCCHIO_PREFIX)
  execute_process(
    COMMAND "${Python_EXECUTABLE}" -c
      "import importlib.metadata as m, pathlib; d = m.distribution('libpinocchio'); print(pathlib.Path(d.locate_file('cmeel.prefix')).resolve())"
    OUTPUT_VARIABLE _pinospine_prefix OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE _pinospine_rc ERROR_QUIET)
  if(NOT _pinospine_rc EQUAL 0 OR NOT IS_DIRECTORY "${_pinospine_prefix}")
    pinospine_skip_kernel("the libpinocchio (pin) wheel is not installed for ${Python_EXECUTABLE}")
  endif()
  set(PINOSPINE_PINOCCHIO_PREFIX "${_pinospine_prefix}")
endif()
list(PREPEND CMAKE_PREFIX_PATH "${PINOSPINE_PINOCCHIO_PREFIX}")
find_package(pinocchio CONFIG QUIET PATHS "${PINOSPINE_PINOCCHIO_PREFIX}" NO_DEFAULT_PATH)
if(NOT pinocchio_FOUND OR NOT TARGET pinocchio::pinocchio_default)
  pinospine_skip_kernel(
    "pinocchio CMake config unusable in ${PINOSPINE_PINOCCHIO_PREFIX} (needs cmeel-eigen, "
    "cmeel-urdfdom-headers, OpenMP; run cmake with --log-level=DEBUG or drop QUIET to see why)")
endif()
message(STATUS "pinospine: kernel against pinocchio ${pinocchio_VERSION} in ${PINOSPINE_PINOCCHIO_PREFIX}")

# ---- the extension ---------------------------------------------------------------------------------
# NOMINSIZE: nanobind's default -Os makes Pinocchio templates several times slower.
nanobind_add_module(_kernel NOMINSIZE cpp/phase_kernel.cpp)
target_link_libraries(_kernel PRIVATE pinocchio::pinocchio_default)
separate_arguments(_pinospine_extra UNIX_COMMAND "${PINOSPINE_KERNEL_EXTRA_FLAGS}")
target_compile_options(_kernel PRIVATE ${_pinospine_extra})
string(TOUPPER "${CMAKE_BUILD_TYPE}" _pinospine_bt)
target_compile_definitions(_kernel PRIVATE
  PINOSPINE_KERNEL_CXX_FLAGS="${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_pinospine_bt}} ${PINOSPINE_KERNEL_EXTRA_FLAGS}")
# At runtime the module sits in <site-packages>/pinospine/ and the wheel's libraries in
# <site-packages>/cmeel.prefix/lib. pinospine also imports pinocchio before the module, which
# loads libpinocchio_default.so and makes the rpath unnecessary when the layout differs
# (editable installs, --target installs, pin in another site dir).
set_target_properties(_kernel PROPERTIES
  INSTALL_RPATH "$ORIGIN/../cmeel.prefix/lib"
  BUILD_RPATH "${PINOSPINE_PINOCCHIO_PREFIX}/lib"
  INSTALL_RPATH_USE_LINK_PATH OFF)
install(TARGETS _kernel LIBRARY DESTINATION pinospine)
