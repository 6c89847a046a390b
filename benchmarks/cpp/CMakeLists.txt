# The C++ floor for the phase kernel, built against the installed pin wheel.
#   cmake -S benchmarks/cpp -B build/floor -DPython_EXECUTABLE=$(which python) && cmake --build build/floor -j1
# Needs (besides pin) cmeel-eigen and cmeel-urdfdom-headers (the pinocchio CMake config wants
# them) in that Python's environment
# (pip install 'pinospine[bench]'). The suite's `floor` family (benchmarks/floor.py) runs build/floor/floor.
cmake_minimum_required(VERSION 3.22...3.31)
project(pinospine_floor LANGUAGES CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(PINOSPINE_FLOOR_EXTRA_FLAGS "" CACHE STRING "Extra compile flags (experiments, e.g. -march=native)")

find_package(Python 3.10 COMPONENTS Interpreter REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import importlib.metadata as m, pathlib; print(pathlib.Path(m.distribution('libpinocchio').locate_file('cmeel.prefix')).resolve())"
  OUTPUT_VARIABLE PINOSPINE_PINOCCHIO_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
list(PREPEND CMAKE_PREFIX_PATH "${PINOSPINE_PINOCCHIO_PREFIX}")
find_package(pinocchio CONFIG REQUIRED PATHS "${PINOSPINE_PINOCCHIO_PREFIX}" NO_DEFAULT_PATH)
message(STATUS "floor: pinocchio ${pinocchio_VERSION} in ${PINOSPINE_PINOCCHIO_PREFIX}")

separate_arguments(_extra UNIX_COMMAND "${PINOSPINE_FLOOR_EXTRA_FLAGS}")
add_executable(floor floor.cpp)
target_link_libraries(floor PRIVATE pinocchio::pinocchio_default)
target_compile_options(floor PRIVATE ${_extra})
set_target_properties(floor PROPERTIES BUILD_RPATH "${PINOSPINE_PINOCCHIO_PREFIX}/lib")
