# The colcon / ament package `helicoid`: the node's executable, built by cargo in the
# repository's cargo workspace, installed where ros2 run and launch_ros look for it, with the
# configuration and the launch files (docs/ros.md, "The colcon package").
#
#   <prefix>/lib/helicoid/helicoid              the executable (ros2 run helicoid helicoid)
#   <prefix>/share/helicoid/config/             hexapod.yaml and scenarios/
#   <prefix>/share/helicoid/launch/             helicoid.launch.py, two_robots.launch.py
#   <prefix>/share/ament_index/resource_index/packages/helicoid   (ament_package())
#
# Cache variables:
#   HELICOID_CARGO_WORKSPACE   the cargo workspace (default: this folder's ../..)
#   HELICOID_CARGO_TARGET_DIR  cargo's target dir (default: $CARGO_TARGET_DIR at configure
#                              time, else <workspace>/target: the one `cargo build` uses, so
#                              colcon build and cargo build share their artifacts)
#   HELICOID_CARGO_EXTRA_ARGS  more `cargo build` arguments (a list, e.g. --offline)
#   CARGO_EXECUTABLE           cargo (default: found on PATH, then ~/.cargo/bin)
cmake_minimum_required(VERSION 3.16)
# No compiler: cargo builds everything.
project(helicoid NONE)

find_package(ament_cmake REQUIRED)

get_filename_component(_helicoid_default_ws "${CMAKE_CURRENT_SOURCE_DIR}/../.." REALPATH)
set(HELICOID_CARGO_WORKSPACE "${_helicoid_default_ws}" CACHE PATH
  "cargo workspace that holds crates/helicoid-node (the repository root)")
if(NOT EXISTS "${HELICOID_CARGO_WORKSPACE}/Cargo.toml"
    OR NOT EXISTS "${HELICOID_CARGO_WORKSPACE}/crates/helicoid-node/Cargo.toml")
  message(FATAL_ERROR
    "helicoid: no cargo workspace with crates/helicoid-node at '${HELICOID_CARGO_WORKSPACE}'. "
    "This package builds the repository it sits in (ros/helicoid of a helicoid clone); "
    "set -DHELICOID_CARGO_WORKSPACE=<clone> otherwise.")
endif()

if(NOT "$ENV{CARGO_TARGET_DIR}" STREQUAL "")
  set(_helicoid_default_target "$ENV{CARGO_TARGET_DIR}")
else()
  set(_helicoid_default_target "${HELICOID_CARGO_WORKSPACE}/target")
endif()
set(HELICOID_CARGO_TARGET_DIR "${_helicoid_default_target}" CACHE PATH
  "cargo target dir (default: the workspace's own, shared with cargo build)")
# cargo reads a relative target dir relative to its working directory: the workspace.
get_filename_component(_helicoid_target "${HELICOID_CARGO_TARGET_DIR}" ABSOLUTE
  BASE_DIR "${HELICOID_CARGO_WORKSPACE}")
set(HELICOID_CARGO_EXTRA_ARGS "" CACHE STRING "more cargo build arguments (a ;-list)")

find_program(CARGO_EXECUTABLE cargo HINTS "$ENV{CARGO_HOME}/bin" "$ENV{HOME}/.cargo/bin")
if(NOT CARGO_EXECUTABLE)
  message(FATAL_ERROR
    "helicoid: cargo not found (PATH, $CARGO_HOME/bin, ~/.cargo/bin). Install a Rust toolchain "
    "(rustup; the workspace's rust-version is in ${HELICOID_CARGO_WORKSPACE}/Cargo.toml) or "
    "pass -DCARGO_EXECUTABLE=/path/to/cargo.")
endif()

set(_helicoid_bin "${_helicoid_target}/release/helicoid")
# Runs on every build (a custom target is always out of date): cargo decides what is up to
# date, so an unchanged tree costs one no-op cargo invocation. The binary is not declared a
# BYPRODUCT: CMake would then treat it as its own output (`clean` would delete it from the
# shared target dir, and CMake 4 warns about installing it).
add_custom_target(helicoid_cargo_build ALL
  COMMAND "${CARGO_EXECUTABLE}" build --release --locked -p helicoid-node --bin helicoid
    --manifest-path "${HELICOID_CARGO_WORKSPACE}/Cargo.toml"
    --target-dir "${_helicoid_target}"
    ${HELICOID_CARGO_EXTRA_ARGS}
  WORKING_DIRECTORY "${HELICOID_CARGO_WORKSPACE}"
  COMMENT "cargo build --release -p helicoid-node --bin helicoid (target dir ${_helicoid_target})"
  USES_TERMINAL
  VERBATIM)

install(PROGRAMS "${_helicoid_bin}" DESTINATION lib/${PROJECT_NAME})
install(DIRECTORY "${HELICOID_CARGO_WORKSPACE}/config/" DESTINATION share/${PROJECT_NAME}/config)
install(FILES
  "${HELICOID_CARGO_WORKSPACE}/launch_scripts/helicoid.launch.py"
  "${HELICOID_CARGO_WORKSPACE}/launch_scripts/two_robots.launch.py"
  DESTINATION share/${PROJECT_NAME}/launch)

ament_package()
