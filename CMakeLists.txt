cmake_minimum_required(VERSION 3.21)
project(prescient VERSION 0.1.0 DESCRIPTION "Prescient teleoperation of humanoid robots" LANGUAGES CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

option(PRESCIENT_BUILD_TESTS "Build the prescient tests" ${PROJECT_IS_TOP_LEVEL})
option(PRESCIENT_BUILD_EXAMPLES "Build the prescient examples" ${PROJECT_IS_TOP_LEVEL})
option(PRESCIENT_BUILD_BENCHMARKS "Build the prescient benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(PRESCIENT_INSTALL "Generate the prescient install target" ${PROJECT_IS_TOP_LEVEL})
option(PRESCIENT_NATIVE "Compile our tests, examples and benchmarks for this machine's CPU (-march=native)" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# The library: header-only, one target.
add_library(prescient INTERFACE)
add_library(prescient::prescient ALIAS prescient)
target_include_directories(prescient INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(prescient INTERFACE cxx_std_20)
target_link_libraries(prescient INTERFACE Eigen3::Eigen)

# Warnings for our own tests, examples and benchmarks only; never on the consumer interface.
if(PRESCIENT_BUILD_TESTS OR PRESCIENT_BUILD_EXAMPLES OR PRESCIENT_BUILD_BENCHMARKS)
  add_library(prescient_dev_flags INTERFACE)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(prescient_dev_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
  endif()
  if(PRESCIENT_NATIVE)
    # The instruction set of the build machine (AVX2/FMA where present): what a robot's control
    # computer would be built with. Off for binaries that must run on another CPU. Consumers of
    # the header-only library choose their own flags; this never reaches the consumer interface.
    include(CheckCXXCompilerFlag)
    check_cxx_compiler_flag(-march=native PRESCIENT_HAS_MARCH_NATIVE)
    if(PRESCIENT_HAS_MARCH_NATIVE)
      target_compile_options(prescient_dev_flags INTERFACE -march=native)
      # Up to AVX2/FMA on x86: with GCC 12, Eigen 3.4's AVX-512 code raises false-positive
      # warnings, and its 512-bit packets measured slower on our matrix sizes (bench_hqp).
      check_cxx_compiler_flag(-mno-avx512f PRESCIENT_HAS_MNO_AVX512F)
      if(PRESCIENT_HAS_MNO_AVX512F AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
        target_compile_options(prescient_dev_flags INTERFACE -mno-avx512f)
      endif()
      if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
        # GCC false positive on Eigen's unaligned AVX loads of small fixed vectors (GCC bug
        # 106247, Eigen issue 2506); real out-of-bounds accesses are the sanitizer build's job.
        target_compile_options(prescient_dev_flags INTERFACE -Wno-array-bounds)
      endif()
    endif()
  endif()
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    # GCC 12 false positive on `"literal" + std::string` (GCC bug 105329).
    target_compile_options(prescient_dev_flags INTERFACE -Wno-restrict)
  endif()
endif()

if(PRESCIENT_INSTALL)
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS prescient EXPORT prescientTargets)
  set(PRESCIENT_CMAKE_DIR ${CMAKE_INSTALL_DATADIR}/cmake/prescient)
  install(EXPORT prescientTargets NAMESPACE prescient:: DESTINATION ${PRESCIENT_CMAKE_DIR})
  configure_package_config_file(cmake/prescientConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/prescientConfig.cmake
    INSTALL_DESTINATION ${PRESCIENT_CMAKE_DIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/prescientConfigVersion.cmake
    COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/prescientConfig.cmake
    ${CMAKE_CURRENT_BINARY_DIR}/prescientConfigVersion.cmake
    DESTINATION ${PRESCIENT_CMAKE_DIR})
endif()

if(PRESCIENT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PRESCIENT_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(PRESCIENT_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
